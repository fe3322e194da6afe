#include "sextant/evaluation/pose_error.h"

#include <algorithm>
#include <cmath>

namespace sextant {

PoseError ComparePoses(const Rigid3& estimated, const Rigid3& truth) {
  PoseError e;
  const Eigen::Matrix3d R =
      truth.rotation.toRotationMatrix() * estimated.rotation.toRotationMatrix().transpose();
  e.rotation_deg = std::acos(std::clamp((R.trace() - 1) / 2, -1.0, 1.0)) * 180 / M_PI;
  e.translation_relative =
      (truth.translation - estimated.translation).norm() / estimated.translation.norm();
  e.centre_m = (truth.Centre() - estimated.Centre()).norm();
  return e;
}

}  // namespace sextant
