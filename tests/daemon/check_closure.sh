#!/usr/bin/env bash
# sextantd's shared-library closure stays lean (issue 17): fewer than MAX libraries (ldd), none
# of the heavy ones that OpenCV's imgcodecs and videoio and the map builder's plotting bring
# (GDAL, HDF5, cairo, pango, FFmpeg, GStreamer), and no direct need of those OpenCV modules.
# They are in the OpenCV codecs plugin, loaded only for videos and uncommon image formats.
#   check_closure.sh SEXTANTD PLUGIN MAX
set -euo pipefail
sextantd=$1
plugin=$2
max=$3
fail=0
closure=$(ldd "$sextantd")
if grep -q "not found" <<< "$closure"; then
  echo "unresolved libraries:"
  grep "not found" <<< "$closure"
  fail=1
fi
count=$(grep -c "=>\|ld-linux" <<< "$closure" || true)
echo "sextantd loads $count shared libraries (at most $((max - 1)) allowed)"
if ((count >= max)); then fail=1; fi
heavy='libgdal|libhdf5|libcairo|libpango|libavcodec|libavformat|libgst'
if grep -E "$heavy" <<< "$closure"; then
  echo "these should not be in sextantd's closure"
  fail=1
fi
if readelf -d "$sextantd" | grep -E "NEEDED.*(opencv_imgcodecs|opencv_videoio)"; then
  echo "sextantd links imgcodecs or videoio directly"
  fail=1
fi
# The test is not vacuous: the plugin is where they went. (ldd's output is kept: grep -q
# leaving a pipe early would fail the pipeline under pipefail.)
plugin_closure=$(ldd "$plugin")
if ! grep -q "libopencv_videoio" <<< "$plugin_closure" ||
  ! grep -qE "$heavy" <<< "$plugin_closure"; then
  echo "$plugin does not bring videoio and its libraries: is the check still right?"
  fail=1
fi
exit $fail
