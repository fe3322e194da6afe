#include "robust_pose.h"

namespace sextant::robust_pose {

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

Rigid3 ApplyUpdate(const Rigid3& pose, const Eigen::Matrix<double, 6, 1>& delta) {
  const Eigen::Vector3d w = delta.head<3>();
  const double angle = w.norm();
  const Eigen::Quaterniond dq =
      angle > 1e-15 ? Eigen::Quaterniond(Eigen::AngleAxisd(angle, w / angle))
                    : Eigen::Quaterniond(1, w.x() / 2, w.y() / 2, w.z() / 2).normalized();
  return {(dq * pose.rotation).normalized(), pose.translation + delta.tail<3>()};
}

std::uint64_t NextRandom(std::uint64_t* state) {
  std::uint64_t& s = *state;
  s ^= s >> 12;
  s ^= s << 25;
  s ^= s >> 27;
  return s * 0x2545F4914F6CDD1DULL;
}

PoseVerdict Verdict(const PoseEstimationOptions& options, int num_inliers, double rms_error_px) {
  if (num_inliers >= options.min_inliers_ok && rms_error_px <= options.max_rms_ok_px) {
    return PoseVerdict::kOk;
  }
  if (num_inliers >= options.min_inliers_weak) return PoseVerdict::kWeak;
  return PoseVerdict::kLost;
}

}  // namespace sextant::robust_pose
