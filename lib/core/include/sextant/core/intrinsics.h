// A camera's intrinsics as one command-line value, in Sextant's (OpenCV's) pixel convention:
// what `sextant calibrate` prints and `sextant locate`, `sextant map reconstruct` and sextantd
// take. One parser and one formatter, so that the text stays the same.
//
//   fx,fy,cx,cy                          PINHOLE
//   fx,fy,cx,cy,k1,k2,p1,p2              OPENCV
//   fx,fy,cx,cy,k1,k2,p1,p2,k3[,k4,k5,k6] FULL_OPENCV (OpenCV's order of distCoeffs)
//   NAME:params                          any model Sextant reads, by COLMAP's name and in its
//                                        parameter order ("fisheye:" = OPENCV_FISHEYE:
//                                        fx,fy,cx,cy,k1,k2,k3,k4, cv::fisheye's order)
#pragma once

#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "sextant/core/camera.h"

namespace sextant {

// The size is left 0x0 (the frames give it). Throws InputError "intrinsics: ..." for an unknown
// model, a value that is not a finite number, a count the model does not take, a focal length
// that is not positive or a principal point below 0.
Camera ParseIntrinsics(std::string_view text);
// The shortest text ParseIntrinsics reads back to the same projection, 12 significant digits.
std::string FormatIntrinsics(const Camera& camera);

// The model whose parameters write a camera out in full: PINHOLE, OPENCV, FULL_OPENCV,
// OPENCV_FISHEYE or THIN_PRISM_FISHEYE (a single-focal model is written in its general form).
CameraModel IntrinsicsForm(CameraModel model);
// The names of the camera's form's parameters, in COLMAP's order (fx, fy, cx, cy, k1, ...).
std::vector<std::string> IntrinsicsFieldNames(const Camera& camera);
// The form's parameters by name, as the JSON reports and the daemon's config write them.
std::map<std::string, double> IntrinsicsFields(const Camera& camera);
// The reverse, from named fields (a config's intrinsics: section). Without a model, PINHOLE,
// OPENCV or FULL_OPENCV by the non-zero terms given. Throws InputError naming a field the model
// does not have that is not 0.
Camera CameraFromFields(std::optional<CameraModel> model,
                        const std::map<std::string, double>& fields);

}  // namespace sextant
