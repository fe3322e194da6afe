#!/usr/bin/env bash
# The disk fills while a map is written: `sextant map build` onto a 128 KiB tmpfs (the map is
# ~800 KiB) must fail with a message naming the file and the cause, and leave neither a partial
# map nor a temporary file. The tmpfs is mounted in a private mount namespace (unshare), so
# nothing is left mounted if the test dies.
#   disk_full.sh SEXTANT SCENE_DIR
set -euo pipefail
sextant=$1
scene=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/full"
set +e
unshare --mount --propagation private bash -c '
  set -e
  mount -t tmpfs -o size=128k tmpfs "$1"
  set +e
  "$2" map build --sfm "$3/desk/train/colmap/sparse_txt" --images "$3/desk/train/images" \
    --out "$1/desk.smap" --no-progress 2> "$4/stderr"
  echo $? > "$4/rc"
  ls -A "$1" > "$4/left"
' _ "$work/full" "$sextant" "$scene" "$work"
unshare_rc=$?
set -e
if [[ $unshare_rc -ne 0 || ! -f "$work/rc" ]]; then
  echo "FAIL: could not mount a tmpfs in a private mount namespace (needs root or user namespaces)"
  exit 1
fi
rc=$(cat "$work/rc")
cat "$work/stderr"
[[ "$rc" == 1 ]] || { echo "FAIL: exit code $rc, expected 1"; exit 1; }
grep -q "cannot write: $work/full/desk.smap: No space left on device" "$work/stderr" ||
  { echo "FAIL: the message does not name the map and the cause"; exit 1; }
if [[ -s "$work/left" ]]; then
  echo "FAIL: left on the full disk:"; cat "$work/left"; exit 1
fi
echo "disk_full: refused with a clear message, nothing left behind"
