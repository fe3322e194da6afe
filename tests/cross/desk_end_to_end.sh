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
synth_options=(--train-views 12 --query-views 6 --video-seconds 1 --supersample 1 --no-progress)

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
    --out "$dir/query_poses.txt" --json "$dir/locate.json"
  "$echo_bin" eval --poses "$dir/query_poses.txt" --truth "$dir/desk/query/cameras_w2c.txt" \
    --report "$dir/locate.json" --json "$dir/locate_eval.json" | tail -n 1
  # The video through sextantd, received by the native echo.
  local domain=$((90 + ${#name}))
  "$echo_bin" echo --domain "$domain" --camera desk --reliable --tum "$dir/video_poses.txt" \
    --format none --profiles "$src/config/dds/sextant-loopback.xml" &
  local echo_pid=$!
  "${sextantd[@]}" --config "$src/config/sextant.yaml" --map "$dir/desk.smap" \
    --replay "$dir/desk/video/rgb.txt" --fps max --dds-domain "$domain" --camera-name desk \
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
import filecmp, json, os, sys
out, a, b = sys.argv[1:]
def load(side, name):
    with open(os.path.join(out, side, name)) as f:
        return json.load(f)
failures = []
# The scene: the same files; which differ in their bytes is printed (rendering is floating
# point, and arm64's FMA rounds differently).
def files(side):
    root = os.path.join(out, side, "desk")
    return sorted(os.path.relpath(os.path.join(d, f), root)
                  for d, _, fs in os.walk(root) for f in fs)
names = files(a)
if names != files(b):
    failures.append("the two scenes hold different files")
differ = [n for n in names if n in files(b) and not filecmp.cmp(
    os.path.join(out, a, "desk", n), os.path.join(out, b, "desk", n), shallow=False)]
print(f"scene: {len(names)} files, {len(differ)} with other bytes"
      + (f" (e.g. {', '.join(differ[:4])})" if differ else ""))
ka, kb = load(a, "map.json")["keypoints"], load(b, "map.json")["keypoints"]
print(f"map: {ka} keypoints ({a}), {kb} ({b})")
if abs(ka - kb) > 0.01 * ka:
    failures.append(f"map keypoints {ka} ({a}) vs {kb} ({b})")
for name, what in (("locate_eval.json", "held-out views"), ("video_eval.json", "video, sextantd -> echo")):
    ea, eb = load(a, name), load(b, name)
    for side, e in ((a, ea), (b, eb)):
        print(f"{what} ({side}): registered {e['registered']}/{e['queried']}, median rotation "
              f"{e['median_rotation_deg']:.4f} deg, centre {1000 * e['median_centre_m']:.2f} mm")
    if eb["registered"] < ea["registered"] - 1:
        failures.append(f"{what}: {b} registered {eb['registered']}, {a} {ea['registered']}")
    # The same accuracy: within 20 % (and 0.01 deg / 0.2 mm) of the native side's medians.
    if eb["median_rotation_deg"] > 1.2 * ea["median_rotation_deg"] + 0.01:
        failures.append(f"{what}: median rotation {eb['median_rotation_deg']:.4f} deg on {b}")
    if eb["median_centre_m"] > 1.2 * ea["median_centre_m"] + 0.0002:
        failures.append(f"{what}: median centre error {eb['median_centre_m']:.5f} m on {b}")
if failures:
    print("FAIL: " + "; ".join(failures))
    sys.exit(1)
print(f"desk end to end: {b} gives the native side's map and accuracy")
PY
