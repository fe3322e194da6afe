// The pipeline's sink in the daemon: every finished frame becomes a pose sample on DDS (the
// ROS convention: world_from_cam with its covariance in the world frame) plus the per-stage
// latencies. Allocation-free per frame: one sample is reused.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>

#include "sextant/core/latest_value.h"
#include "sextant/dds/publisher.h"
#include "sextant/pipeline/stages.h"

namespace sextant::daemon {

// What the status report needs to know of the latest frame.
struct LastFrame {
  std::uint64_t published = 0;  // frames published so far
  std::uint64_t ok = 0;         // of them with a pose, by verdict
  std::uint64_t weak = 0;
  dds::TrackingState state = dds::TrackingState::kLost;
  float total_ms = 0;
  std::int64_t first_publish_ns = 0;  // when the first pose went out (monotonic clock)
  int inliers = 0;                    // of the last frame
  // Capture-to-publish latencies of the last kRecent frames (a ring; `published` counts them),
  // for the diagnostics' p50 and p99.
  static constexpr std::size_t kRecent = 128;
  std::array<float, kRecent> recent_total_ms{};
};

dds::TrackingState StateOf(PoseVerdict verdict);
// The sample for a finished frame.
void FillPoseSample(const Frame& frame, dds::PoseSample* sample);

class DdsSink : public PoseSink {
 public:
  explicit DdsSink(dds::Publisher* publisher) : publisher_(publisher) {}
  void Publish(const Frame& frame) noexcept override;
  // Read by one other thread (the status report).
  LatestValue<LastFrame>& last() { return last_; }
  std::uint64_t failures() const { return failures_.load(std::memory_order_relaxed); }

 private:
  dds::Publisher* publisher_;
  dds::PoseSample sample_;
  LastFrame frame_;  // filled here, handed over through last_
  LatestValue<LastFrame> last_;
  std::atomic<std::uint64_t> failures_{0};
};

}  // namespace sextant::daemon
