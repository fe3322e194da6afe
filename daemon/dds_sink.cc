#include "dds_sink.h"

#include "sextant/localize/world_pose.h"

namespace sextant::daemon {
namespace {

float Ms(std::int64_t ns) { return static_cast<float>(static_cast<double>(ns) * 1e-6); }

}  // namespace

dds::TrackingState StateOf(PoseVerdict verdict) {
  switch (verdict) {
    case PoseVerdict::kOk:
      return dds::TrackingState::kTracking;
    case PoseVerdict::kWeak:
      return dds::TrackingState::kWeak;
    case PoseVerdict::kLost:
      break;
  }
  return dds::TrackingState::kLost;
}

void FillPoseSample(const Frame& frame, dds::PoseSample* sample) {
  dds::PoseSample& s = *sample;
  const LocalizationResult& r = frame.result;
  s.frame = frame.stamp.sequence;
  s.stamp_ns = frame.stamp.capture_realtime_ns;
  s.source_time_s = frame.stamp.source_time_s;
  s.state = StateOf(r.pose.verdict);
  if (s.state != dds::TrackingState::kLost) {
    s.world_from_cam = r.pose.cam_from_world.Inverse();
    s.covariance = WorldPoseCovariance(r.pose.cam_from_world, r.pose.covariance);
  } else {
    s.world_from_cam = Rigid3{};
    s.covariance.setZero();
  }
  s.inliers = r.pose.num_inliers;
  s.matches = r.matches;
  s.keypoints = r.keypoints;
  s.rms_px = r.pose.rms_error_px;
  s.mode = r.mode == MatchingMode::kGuided ? 1 : 0;
  const StageTimes& t = frame.times;
  s.latency.queue_ms = Ms(t.extract_start_ns - frame.stamp.capture_monotonic_ns);
  s.latency.extract_ms = Ms(t.extract_end_ns - t.extract_start_ns);
  s.latency.match_ms = static_cast<float>(r.timings.matching_ms);
  s.latency.pose_ms = static_cast<float>(r.timings.pose_ms);
  s.latency.total_ms = Ms(t.publish_ns - frame.stamp.capture_monotonic_ns);
}

void DdsSink::Publish(const Frame& frame) noexcept {
  FillPoseSample(frame, &sample_);
  if (!publisher_->PublishPose(sample_)) failures_.fetch_add(1, std::memory_order_relaxed);
  LastFrame& f = frame_;
  if (f.published == 0) f.first_publish_ns = MonotonicNs();
  f.recent_total_ms[f.published % LastFrame::kRecent] = sample_.latency.total_ms;
  ++f.published;
  f.ok += sample_.state == dds::TrackingState::kTracking;
  f.weak += sample_.state == dds::TrackingState::kWeak;
  f.state = sample_.state;
  f.total_ms = sample_.latency.total_ms;
  f.inliers = sample_.inliers;
  last_.Publish(f);
}

}  // namespace sextant::daemon
