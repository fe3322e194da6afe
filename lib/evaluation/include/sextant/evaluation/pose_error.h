// The error of an estimated pose against its ground truth (the paper's eq. 3 and 4).
#pragma once

#include "sextant/core/rigid3.h"

namespace sextant {

struct PoseError {
  double rotation_deg = 0;          // eq. (4): angle of R_true R_est^T
  double translation_relative = 0;  // eq. (3): |t_true - t_est| / |t_est|
  double centre_m = 0;              // distance between the camera centres (world units)
};
PoseError ComparePoses(const Rigid3& estimated, const Rigid3& truth);

}  // namespace sextant
