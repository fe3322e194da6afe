#!/usr/bin/env bash
# Runs the journey of docs/your-camera.md as written: each block marked <!-- journey: NAME -->,
# in a scratch folder, with only the substitutions that page's last section lists (the fake
# camera for /dev/video0, a DDS domain of its own).
# usage: your_camera_test.sh DOC SEXTANT SEXTANTD SOURCE_DIR SCENE_DIR DOMAIN
set -euo pipefail
doc=$1 sextant=$2 sextantd=$3 source_dir=$4 scene=$5 domain=$6

work=$(mktemp -d "${TMPDIR:-/tmp}/sextant-journey.XXXXXX")
daemon_pid=""
cleanup() {
  if [[ -n $daemon_pid ]]; then
    kill -TERM -- "-$daemon_pid" 2>/dev/null || true
    wait "$daemon_pid" 2>/dev/null || true
  fi
  [[ -n ${KEEP_JOURNEY:-} ]] || rm -rf "$work"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*" >&2
  for log in "$work"/*.log; do
    [[ -f $log ]] && { echo "--- $(basename "$log")" >&2; tail -n 30 "$log" >&2; }
  done
  exit 1
}

mkdir "$work/bin"
ln -s "$sextant" "$work/bin/sextant"
ln -s "$sextantd" "$work/bin/sextantd"
export PATH="$work/bin:$PATH"
ln -s "$source_dir/config" "$work/config"
cd "$work"
set -m  # each background step in a process group of its own, so Ctrl-C reaches all of it

# The shell block after <!-- journey: NAME -->.
block() {
  awk -v marker="<!-- journey: $1 -->" '
    $0 == marker { found = 1; next }
    found && /^```sh$/ { inside = 1; next }
    inside && /^```$/ { exit }
    inside { print }' "$doc"
}
# The block with the camera (argument 2) and the DDS domain substituted.
step() {
  local text
  text=$(block "$1")
  [[ -n $text ]] || fail "no journey block '$1' in $doc"
  text=${text//\/dev\/video0/\'$2\'}
  text=${text//sextantd /sextantd --dds-domain $domain }
  text=${text//sextant echo /sextant echo --domain $domain }
  printf '%s\n' "$text"
}
# Listed frames of a TUM list (0 when it does not exist yet).
listed() { grep -vc '^#' "$1" 2>/dev/null || true; }

# A recording block, stopped with Ctrl-C once the fake has filmed all `frames` (it unplugs
# itself after the last one).
record() {
  local name=$1 frames_source=$2 frames=$3 out=$4
  echo "== $name: $(step "$name" "fake:$frames_source?unplug_at=$frames")"
  bash -c "$(step "$name" "fake:$frames_source?unplug_at=$frames")" > "$name.log" 2>&1 &
  local pid=$!
  for ((i = 0; i < 300; ++i)); do
    [[ $(listed "$out.part/rgb.txt") -ge $frames ]] && break
    sleep 0.1
  done
  sleep 0.3
  kill -INT -- "-$pid"
  wait "$pid" || fail "$name exited $?"
  [[ $(listed "$out/rgb.txt") -eq $frames ]] ||
    fail "$name: $(listed "$out/rgb.txt") frames in $out/rgb.txt, expected $frames"
  [[ ! -e $out.part ]] || fail "$name left $out.part"
}
run() {
  local name=$1
  echo "== $name: $(step "$name" unused)"
  bash -c "$(step "$name" unused)" > "$name.log" 2>&1 || fail "$name exited $?"
}
# |a - b| <= tolerance
near() { awk -v a="$1" -v b="$2" -v t="$3" 'BEGIN { d = a - b; if (d < 0) d = -d; exit !(d <= t) }'; }

# The board the camera films: 24 views through the desk scene's camera.
sextant synth --board chessboard:9x6:0.025 --out board-views --board-views 24 --supersample 2 \
  --fx 525 --fy 525 --cx 319.5 --cy 239.5 --no-progress > synth.log 2>&1 || fail "synth --board"

record record-board "$work/board-views/images" 24 board
run calibrate
IFS=, read -r fx fy cx cy _ < calib/intrinsics.txt
echo "calibrated: fx $fx fy $fy cx $cx cy $cy (true 525 525 319.5 239.5)"
near "$fx" 525 2.6 && near "$fy" 525 2.6 || fail "focal length $fx, $fy: not within 0.5 % of 525"
near "$cx" 319.5 1.5 && near "$cy" 239.5 1.5 || fail "principal point $cx, $cy: not within 1.5 px"

record record-room "$scene/desk/video/rgb.txt" 60 room
run reconstruct
grep -E "^model: [0-9]+ of [0-9]+ frames registered" reconstruct.log || fail "no model line"
grep -E "^time: " reconstruct.log || true
keypoints=$(awk '$1 == "keypoints" { print $2 }' reconstruct.log)
[[ ${keypoints:-0} -gt 100 ]] || fail "the map has ${keypoints:-no} keypoints"
echo "map: $keypoints keypoints"

echo "== run: $(step run "fake:$scene/desk/video/rgb.txt")"
bash -c "$(step run "fake:$scene/desk/video/rgb.txt")" > run.log 2>&1 &
daemon_pid=$!
echo "== watch: $(step watch unused)"
timeout 120 bash -c "$(step watch unused)" > watch.log 2>&1 || fail "watch exited $?"
poses=$(grep -c " ok " watch.log || true)
echo "watch: $(grep -vc '^$' watch.log) lines, $poses of them poses in state ok"
[[ $poses -ge 25 ]] || fail "only $poses of 30 poses tracked (ok)"
kill -TERM -- "-$daemon_pid"
wait "$daemon_pid" || fail "sextantd exited $? after SIGTERM"
daemon_pid=""
echo "journey passed"
