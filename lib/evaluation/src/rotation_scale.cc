#include "sextant/evaluation/rotation_scale.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>

namespace sextant {
namespace {

// The turn from camera i to camera j as a rotation vector in camera i's axes.
Eigen::Vector3d TurnBetween(const Rigid3& cam_i_from_world, const Rigid3& cam_j_from_world) {
  const Eigen::AngleAxisd turn(cam_i_from_world.rotation * cam_j_from_world.rotation.conjugate());
  return turn.angle() * turn.axis();
}

}  // namespace

RotationScale MeasureRotationScale(const std::vector<Rigid3>& estimated,
                                   const std::vector<Rigid3>& truth, std::size_t neighbours) {
  constexpr double kMinTurnRad = 0.05 * M_PI / 180;
  const std::size_t n = std::min(estimated.size(), truth.size());
  double pan_tilt_xy = 0, pan_tilt_xx = 0, roll_xy = 0, roll_xx = 0;
  RotationScale scale;
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j <= std::min(n - 1, i + neighbours); ++j) {
      const Eigen::Vector3d true_turn = TurnBetween(truth[i], truth[j]);
      if (true_turn.norm() < kMinTurnRad) continue;
      const Eigen::Vector3d estimated_turn = TurnBetween(estimated[i], estimated[j]);
      pan_tilt_xy += true_turn.head<2>().dot(estimated_turn.head<2>());
      pan_tilt_xx += true_turn.head<2>().squaredNorm();
      roll_xy += true_turn.z() * estimated_turn.z();
      roll_xx += true_turn.z() * true_turn.z();
      ++scale.pairs;
    }
  }
  if (pan_tilt_xx > 0) scale.pan_tilt = pan_tilt_xy / pan_tilt_xx;
  if (roll_xx > 0) scale.roll = roll_xy / roll_xx;
  return scale;
}

}  // namespace sextant
