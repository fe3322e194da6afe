// A camera's intrinsics as one command-line value, "fx,fy,cx,cy[,k1,k2,p1,p2]" in Sextant's
// (OpenCV's) pixel convention: what `sextant calibrate` prints and `sextant locate` and
// `sextant map reconstruct` take. One parser and one formatter, so that the text stays the same.
#pragma once

#include <map>
#include <string>
#include <string_view>

#include "sextant/core/camera.h"

namespace sextant {

// PINHOLE from 4 values, OPENCV from 8; the size is left 0x0 (the frames give it). Throws
// InputError "intrinsics: ..." for a value that is not a finite number, a count other than 4 or
// 8, a focal length that is not positive or a principal point below 0.
Camera ParseIntrinsics(std::string_view text);
// All 8 values, 12 significant digits: what ParseIntrinsics reads back.
std::string FormatIntrinsics(const Camera& camera);
// fx, fy, cx, cy, k1, k2, p1, p2 by name, as the JSON reports write them.
std::map<std::string, double> IntrinsicsFields(const Camera& camera);

}  // namespace sextant
