#!/usr/bin/env bash
# CTest fixture: renders a small built-in desk scene with a 2 s video and builds its map, once
# per build folder (the output is deterministic; a stamp of the binary's version and these
# options tells when it must be made again).
#   make_scene.sh SEXTANT_BINARY OUT_DIR [SYNTH_OPTIONS...]
# SYNTH_OPTIONS, when given, replace the default ones (another lens, size or scene).
set -euo pipefail
sextant=$1
out=$2
shift 2
options="--train-views 16 --query-views 0 --video-seconds 2 --supersample 2"
(($# > 0)) && options="$*"
map_options="--extractor sextant-sift"  # the real-time extractor, as a camera box would use
stamp="$("$sextant" --version) $options $map_options"
if [[ -f "$out/desk.smap" && "$(cat "$out/stamp" 2>/dev/null)" == "$stamp" ]]; then
  echo "make_scene: $out is up to date"
  exit 0
fi
rm -rf "$out"
mkdir -p "$out"
# shellcheck disable=SC2086
"$sextant" synth --out "$out/desk" $options --no-progress
"$sextant" map build --sfm "$out/desk/train/colmap/sparse_txt" --images "$out/desk/train/images" \
  --out "$out/desk.smap" $map_options --no-progress
echo "$stamp" > "$out/stamp"
