#!/usr/bin/env bash
# CTest fixture: rendered rigs with exact truth (sextant synth --rig, docs/synth.md), 4 s at
# 15 fps in a closed room, beside the daemon's scene (make_scene.sh, once per build folder):
#   tri      three cameras 120 degrees apart (front, left, right) and its map, made from the
#            table's views and 16 rig poses all around
#   tri_late the same rig on the same path with `left` rendered and stamped 20 ms late (the
#            training views are not used: tri's map serves it)
#   make_rig_scenes.sh SEXTANT_BINARY OUT_DIR
set -euo pipefail
sextant=$1
out=$2
here=$(dirname "$0")
common="--rig tri --query-views 0 --video-seconds 4 --fps 15 --supersample 2"
"$here/make_scene.sh" "$sextant" "$out/tri" $common
late="$common --train-views 2 --rig-train-sets 0 --rig-offset left:0.02"
stamp="$("$sextant" --version) $late"
if [[ -f "$out/tri_late/desk/rig/rig.yaml" && "$(cat "$out/tri_late/stamp" 2>/dev/null)" == "$stamp" ]]; then
  echo "make_rig_scenes: $out/tri_late is up to date"
  exit 0
fi
rm -rf "$out/tri_late"
mkdir -p "$out/tri_late"
# shellcheck disable=SC2086
"$sextant" synth --out "$out/tri_late/desk" $late --no-progress
echo "$stamp" > "$out/tri_late/stamp"
