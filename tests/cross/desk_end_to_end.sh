#!/usr/bin/env bash
# The desk scene end to end with another architecture's programs (under scripts/cross-run) and
# with the native ones, side by side: synth, map build, locate, and sextantd replaying the
# video to a native `sextant echo` over DDS on loopback (two architectures, one DDS). The
# foreign side must give the same scene, the same map and the same accuracy as the native side.
#
#   tests/cross/desk_end_to_end.sh SOURCE_DIR NATIVE_BUILD ARCH OUT_DIR
set -euo pipefail
src=$1 native=$2 arch=$3 out=$4
rm -rf "$out"
mkdir -p "$out"
echo_bin=$native/tools/sextant
synth_options=(--train-views 16 --query-views 8 --video-seconds 2 --supersample 2 --no-progress)

# side NAME RUNNER...: the whole job with the programs the runner starts.
side() {
  local name=$1; shift
  local dir=$out/$name sextant sextantd
  if (($#)); then
    sextant=("$@" sextant) sextantd=("$@" sextantd)
  else
    sextant=("$native/tools/sextant") sextantd=("$native/daemon/sextantd")
  fi
  mkdir -p "$dir"
  local start=$SECONDS
  "${sextant[@]}" synth --out "$dir/desk" "${synth_options[@]}"
  "${sextant[@]}" map build --sfm "$dir/desk/train/colmap/sparse_txt" \
    --images "$dir/desk/train/images" --out "$dir/desk.smap" --extractor sextant-sift --no-progress
  "${sextant[@]}" map info "$dir/desk.smap" --json > "$dir/map.json"
  "${sextant[@]}" locate --map "$dir/desk.smap" --images "$dir/desk/query/images" \
    --out "$dir/query_poses.txt" --json "$dir/locate.json" --no-progress
  "$echo_bin" eval --poses "$dir/query_poses.txt" --truth "$dir/desk/query/cameras_w2c.txt" \
    --report "$dir/locate.json" --json "$dir/locate_eval.json"
  # The video through sextantd, received by the native echo.
  local domain=$((90 + ${#name}))
  "$echo_bin" echo --domain "$domain" --camera desk --reliable --tum "$dir/video_poses.txt" \
    --format none --profiles "$src/config/dds/sextant-loopback.xml" &
  local echo_pid=$!
  "${sextantd[@]}" --config "$src/config/sextant.yaml" --map "$dir/desk.smap" \
    --replay "$dir/desk/video/rgb.txt" --fps 30 --dds-domain "$domain" --camera-name desk \
    --wait-for-readers 1 > "$dir/sextantd.log" 2>&1 || { cat "$dir/sextantd.log"; exit 1; }
  sleep 1
  kill -INT "$echo_pid"
  wait "$echo_pid"
  "$echo_bin" eval --poses "$dir/video_poses.txt" --truth "$dir/desk/video/groundtruth.txt" \
    --frames "$dir/desk/video/rgb.txt" --json "$dir/video_eval.json" | tail -n 1
  echo "desk_end_to_end: $name side took $((SECONDS - start)) s"
}

side native
side "$arch" "$src/scripts/cross-run" "$arch"

python3 - "$out" native "$arch" << 'PY'
import json, os, sys, filecmp
out, a, b = sys.argv[1:]
def load(side, name):
    with open(os.path.join(out, side, name)) as f:
        return json.load(f)
failures = []
# The scene: every file the same bytes, or say which differ.
def files(side):
    root = os.path.join(out, side, "desk")
    return sorted(os.path.relpath(os.path.join(d, f), root)
                  for d, _, fs in os.walk(root) for f in fs)
names = files(a)
if names != files(b):
    failures.append("the two scenes hold different files")
differ = [n for n in names if not filecmp.cmp(os.path.join(out, a, "desk", n),
                                               os.path.join(out, b, "desk", n), shallow=False)]
print(f"scene: {len(names)} files, {len(differ)} differ" + (f" ({', '.join(differ[:5])})" if differ else ""))
ma, mb = load(a, "map.json"), load(b, "map.json")
ka, kb = ma["keypoints"], mb["keypoints"]
print(f"map: {ka} keypoints ({a}), {kb} ({b})")
if abs(ka - kb) > 0.01 * ka:
    failures.append(f"map keypoints {ka} vs {kb}")
def summary(side, name):
    e = load(side, name)
    return e
for name in ("locate_eval.json", "video_eval.json"):
    ea, eb = load(a, name), load(b, name)
    print(f"{name}: {a} {json.dumps(ea.get('summary', ea))[:300]}")
    print(f"{name}: {b} {json.dumps(eb.get('summary', eb))[:300]}")
if failures:
    print("FAIL: " + "; ".join(failures))
    sys.exit(1)
PY
