#include "input_checks.h"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "sextant/core/error.h"

namespace sextant::dds {

void InputCheckOptions::Check() const {
  const auto require = [](bool ok, const char* field, double value, const char* what) {
    if (!ok) throw InputError(fmt::format("dds.inputs.{}: {} must be {}", field, value, what));
  };
  require(max_future_s >= 0 && std::isfinite(max_future_s), "max_future_s", max_future_s,
          ">= 0 seconds");
  require(initial_pose_min_interval_s >= 0 && std::isfinite(initial_pose_min_interval_s),
          "initial_pose_min_interval_s", initial_pose_min_interval_s, ">= 0 seconds");
  require(map_margin_m > 0 && std::isfinite(map_margin_m), "map_margin_m", map_margin_m,
          "> 0 metres");
  require(max_odom_past_s > 0 && std::isfinite(max_odom_past_s), "max_odom_past_s", max_odom_past_s,
          "> 0 seconds");
  require(max_odom_speed_mps > 0 && std::isfinite(max_odom_speed_mps), "max_odom_speed_mps",
          max_odom_speed_mps, "> 0 m/s");
  require(max_odom_turn_rate_rps > 0 && std::isfinite(max_odom_turn_rate_rps),
          "max_odom_turn_rate_rps", max_odom_turn_rate_rps, "> 0 rad/s");
}

std::uint64_t InputCounters::initial_pose_refused() const {
  return initial_pose_not_finite + initial_pose_bad_quaternion + initial_pose_bad_covariance +
         initial_pose_wrong_frame + initial_pose_outside_map + initial_pose_future_stamp +
         initial_pose_too_soon;
}

std::uint64_t InputCounters::odometry_refused() const {
  return odometry_not_finite + odometry_bad_quaternion + odometry_future_stamp +
         odometry_old_stamp + odometry_out_of_order + odometry_jump;
}

std::vector<std::pair<std::string, std::uint64_t>> InputCounters::Named() const {
  return {
      {"initial_pose_accepted", initial_pose_accepted},
      {"initial_pose_not_finite", initial_pose_not_finite},
      {"initial_pose_bad_quaternion", initial_pose_bad_quaternion},
      {"initial_pose_bad_covariance", initial_pose_bad_covariance},
      {"initial_pose_wrong_frame", initial_pose_wrong_frame},
      {"initial_pose_outside_map", initial_pose_outside_map},
      {"initial_pose_future_stamp", initial_pose_future_stamp},
      {"initial_pose_too_soon", initial_pose_too_soon},
      {"odometry_accepted", odometry_accepted},
      {"odometry_not_finite", odometry_not_finite},
      {"odometry_bad_quaternion", odometry_bad_quaternion},
      {"odometry_future_stamp", odometry_future_stamp},
      {"odometry_old_stamp", odometry_old_stamp},
      {"odometry_out_of_order", odometry_out_of_order},
      {"odometry_jump", odometry_jump},
  };
}

namespace internal {

const char* VerdictName(InitialPoseVerdict verdict) {
  switch (verdict) {
    case InitialPoseVerdict::kAccepted:
      return "accepted";
    case InitialPoseVerdict::kNotFinite:
      return "not_finite";
    case InitialPoseVerdict::kBadQuaternion:
      return "bad_quaternion";
    case InitialPoseVerdict::kBadCovariance:
      return "bad_covariance";
    case InitialPoseVerdict::kWrongFrame:
      return "wrong_frame";
    case InitialPoseVerdict::kOutsideMap:
      return "outside_map";
    case InitialPoseVerdict::kFutureStamp:
      return "future_stamp";
    case InitialPoseVerdict::kTooSoon:
      return "too_soon";
    case InitialPoseVerdict::kCount:
      break;
  }
  return "?";
}

const char* VerdictName(OdometryVerdict verdict) {
  switch (verdict) {
    case OdometryVerdict::kAccepted:
      return "accepted";
    case OdometryVerdict::kNotFinite:
      return "not_finite";
    case OdometryVerdict::kBadQuaternion:
      return "bad_quaternion";
    case OdometryVerdict::kFutureStamp:
      return "future_stamp";
    case OdometryVerdict::kOldStamp:
      return "old_stamp";
    case OdometryVerdict::kOutOfOrder:
      return "out_of_order";
    case OdometryVerdict::kJump:
      return "jump";
    case OdometryVerdict::kCount:
      break;
  }
  return "?";
}

namespace {

std::int64_t Nanoseconds(double seconds) { return static_cast<std::int64_t>(seconds * 1e9); }

bool Finite(const WirePose& wire) { return wire.position.allFinite() && wire.xyzw.allFinite(); }

}  // namespace

std::optional<Eigen::Quaterniond> UnitQuaternion(const Eigen::Vector4d& xyzw) {
  const double norm = xyzw.norm();
  if (!(std::abs(norm - 1.0) <= kMaxQuaternionError)) return std::nullopt;
  return Eigen::Quaterniond(xyzw[3] / norm, xyzw[0] / norm, xyzw[1] / norm, xyzw[2] / norm);
}

bool IsCovariance(const Matrix6d& covariance) {
  const double scale = covariance.cwiseAbs().maxCoeff();
  const double tolerance = 1e-6 * std::max(scale, 1e-12);
  if ((covariance - covariance.transpose()).cwiseAbs().maxCoeff() > tolerance) return false;
  if ((covariance.diagonal().array() < 0).any()) return false;
  if (scale == 0) return true;  // all zero: "unknown", as `ros2 topic pub` sends
  const Eigen::SelfAdjointEigenSolver<Matrix6d> solver(covariance, Eigen::EigenvaluesOnly);
  if (solver.info() != Eigen::Success) return false;
  return solver.eigenvalues().minCoeff() >= -1e-6 * solver.eigenvalues().maxCoeff();
}

void InitialPoseCheck::SetMapBounds(const Eigen::Vector3d& min, const Eigen::Vector3d& max) {
  const Eigen::Vector3d margin = Eigen::Vector3d::Constant(options_.map_margin_m);
  bounds_ = Eigen::AlignedBox3d(min - margin, max + margin);
  have_bounds_ = min.allFinite() && max.allFinite() && (min.array() <= max.array()).all();
}

InitialPoseVerdict InitialPoseCheck::Check(const WirePose& wire, const Matrix6d& covariance,
                                           std::int64_t realtime_now_ns,
                                           std::int64_t monotonic_now_ns, Rigid3* pose) {
  if (!Finite(wire) || !covariance.allFinite()) return InitialPoseVerdict::kNotFinite;
  const std::optional<Eigen::Quaterniond> rotation = UnitQuaternion(wire.xyzw);
  if (!rotation) return InitialPoseVerdict::kBadQuaternion;
  if (!IsCovariance(covariance)) return InitialPoseVerdict::kBadCovariance;
  if (wire.stamp_ns > realtime_now_ns + Nanoseconds(options_.max_future_s)) {
    return InitialPoseVerdict::kFutureStamp;
  }
  if (have_bounds_ && !bounds_.contains(wire.position)) return InitialPoseVerdict::kOutsideMap;
  if (last_accepted_ns_ &&
      monotonic_now_ns - *last_accepted_ns_ < Nanoseconds(options_.initial_pose_min_interval_s)) {
    return InitialPoseVerdict::kTooSoon;
  }
  last_accepted_ns_ = monotonic_now_ns;
  pose->rotation = *rotation;
  pose->translation = wire.position;
  return InitialPoseVerdict::kAccepted;
}

OdometryVerdict OdometryCheck::Check(const WirePose& wire, std::int64_t realtime_now_ns,
                                     Rigid3* transform) {
  if (!Finite(wire)) return OdometryVerdict::kNotFinite;
  const std::optional<Eigen::Quaterniond> rotation = UnitQuaternion(wire.xyzw);
  if (!rotation) return OdometryVerdict::kBadQuaternion;
  if (wire.stamp_ns > realtime_now_ns + Nanoseconds(options_.max_future_s)) {
    return OdometryVerdict::kFutureStamp;
  }
  if (wire.stamp_ns < realtime_now_ns - Nanoseconds(options_.max_odom_past_s)) {
    return OdometryVerdict::kOldStamp;
  }
  if (last_stamp_ns_) {
    if (wire.stamp_ns < *last_stamp_ns_) return OdometryVerdict::kOutOfOrder;
    // The time since the last accepted sample bounds how far the base can have gone.
    const double dt = std::max(static_cast<double>(wire.stamp_ns - *last_stamp_ns_) * 1e-9,
                               InputCheckOptions::kMinJumpIntervalS);
    const double distance = (wire.position - last_.translation).norm();
    const double angle = rotation->angularDistance(last_.rotation);
    if (distance > options_.max_odom_speed_mps * dt ||
        angle > options_.max_odom_turn_rate_rps * dt) {
      return OdometryVerdict::kJump;
    }
  }
  last_stamp_ns_ = wire.stamp_ns;
  last_.rotation = *rotation;
  last_.translation = wire.position;
  *transform = last_;
  return OdometryVerdict::kAccepted;
}

}  // namespace internal
}  // namespace sextant::dds
