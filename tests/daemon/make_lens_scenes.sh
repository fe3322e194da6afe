#!/usr/bin/env bash
# CTest fixture: the desk with walls through three lenses, each with 8 held-out views, a 2 s
# video and its map (make_scene.sh, once per build folder):
#   pinhole  640x480, f 525 (60 degrees across)
#   fisheye  1280x960 OPENCV_FISHEYE, 190 degrees across its width (f 360 px per radian)
#   wide     960x720 FULL_OPENCV, a strong barrel lens of 126 degrees across, 155 on the
#            diagonal (rational k1, k4)
#   kinect   640x480 with TUM RGB-D's published Kinect lens (fr1: k1 0.26, k2 -0.95, k3 1.16),
#            a 4 s video: for a map made from the video alone (lenses_test)
# The fisheye and the wide lens see each degree with about as many pixels as the pinhole at
# the centre: their sizes are chosen so, so that the comparison is of the lens model, not of
# the angular resolution (docs/calibration.md gives the figures at 640x480 too).
#   make_lens_scenes.sh SEXTANT_BINARY OUT_DIR
set -euo pipefail
sextant=$1
out=$2
here=$(dirname "$0")
common="--walls --train-views 16 --query-views 8 --video-seconds 2 --supersample 2"
"$here/make_scene.sh" "$sextant" "$out/pinhole" $common
"$here/make_scene.sh" "$sextant" "$out/fisheye" $common --width 1280 --height 960 \
  --intrinsics fisheye:360,360,639.5,479.5,-0.01,0.002,0,0
"$here/make_scene.sh" "$sextant" "$out/wide" $common --width 960 --height 720 \
  --intrinsics 532,532,479.5,359.5,0.1,0.002,0.001,-0.0005,0,0.5,0.01,0
"$here/make_scene.sh" "$sextant" "$out/kinect" --walls --train-views 16 --query-views 8 \
  --video-seconds 4 --supersample 2 \
  --intrinsics 517.3,516.5,318.6,255.3,0.2624,-0.9531,-0.0054,0.0026,1.1633
