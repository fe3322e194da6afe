// The checks of what a publisher reads from the network (rt/initialpose, odometry on rt/tf),
// apart from Fast DDS so that they are tested alone. Each returns the sample's verdict; none
// allocates, locks or throws.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <optional>

#include "sextant/core/rigid3.h"
#include "sextant/dds/publisher.h"
#include "sextant/dds/samples.h"

namespace sextant::dds::internal {

enum class InitialPoseVerdict : std::uint8_t {
  kAccepted,
  kNotFinite,
  kBadQuaternion,
  kBadCovariance,
  kWrongFrame,
  kOutsideMap,
  kFutureStamp,
  kTooSoon,
  kCount,
};
enum class OdometryVerdict : std::uint8_t {
  kAccepted,
  kNotFinite,
  kBadQuaternion,
  kFutureStamp,
  kOldStamp,
  kOutOfOrder,
  kJump,
  kCount,
};
const char* VerdictName(InitialPoseVerdict verdict);  // "not_finite", ...
const char* VerdictName(OdometryVerdict verdict);

// A pose as it came off the wire: the quaternion not yet normalised.
struct WirePose {
  std::int64_t stamp_ns = 0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Vector4d xyzw = {0, 0, 0, 1};
};

// The quaternion of `xyzw` normalised, or nothing when its norm is off by more than
// kMaxQuaternionError (the caller checked it is finite).
std::optional<Eigen::Quaterniond> UnitQuaternion(const Eigen::Vector4d& xyzw);

// Symmetric within 1e-6 of its largest entry, no negative diagonal, and no eigenvalue below
// -1e-6 of the largest (Eigen's fixed-size solver: no allocation).
bool IsCovariance(const Matrix6d& covariance);

// rt/initialpose: every check but the frame (the caller compares the string). On kAccepted,
// *pose is the sent pose with a unit quaternion.
class InitialPoseCheck {
 public:
  explicit InitialPoseCheck(const InputCheckOptions& options) : options_(options) {}
  void SetMapBounds(const Eigen::Vector3d& min, const Eigen::Vector3d& max);
  InitialPoseVerdict Check(const WirePose& wire, const Matrix6d& covariance,
                           std::int64_t realtime_now_ns, std::int64_t monotonic_now_ns,
                           Rigid3* pose);

 private:
  InputCheckOptions options_;
  bool have_bounds_ = false;
  Eigen::AlignedBox3d bounds_;                    // grown by the margin
  std::optional<std::int64_t> last_accepted_ns_;  // monotonic
};

// Odometry (odom -> base): checks each sample against the clock and the last accepted one.
class OdometryCheck {
 public:
  explicit OdometryCheck(const InputCheckOptions& options) : options_(options) {}
  OdometryVerdict Check(const WirePose& wire, std::int64_t realtime_now_ns, Rigid3* transform);

 private:
  InputCheckOptions options_;
  std::optional<std::int64_t> last_stamp_ns_;
  Rigid3 last_;
};

// Counts per verdict, bumped on Fast DDS's threads and read by any (relaxed).
template <typename Verdict>
class VerdictCounts {
 public:
  void Add(Verdict v) {
    counts_[static_cast<std::size_t>(v)].fetch_add(1, std::memory_order_relaxed);
  }
  std::uint64_t Get(Verdict v) const {
    return counts_[static_cast<std::size_t>(v)].load(std::memory_order_relaxed);
  }

 private:
  std::array<std::atomic<std::uint64_t>, static_cast<std::size_t>(Verdict::kCount)> counts_{};
};

}  // namespace sextant::dds::internal
