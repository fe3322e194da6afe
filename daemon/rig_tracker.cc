#include "rig_tracker.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "sextant/core/clock.h"
#include "sextant/localize/world_pose.h"

namespace sextant::daemon {
namespace {

float Ms(std::int64_t ns) { return static_cast<float>(static_cast<double>(ns) * 1e-6); }

// Frames of one camera in the rig's hands at once: those waiting for their set, one being
// solved, and room for the locate stage to hand over the next. Lossless, no more than the
// queue holds: the locate stage waits for a slot before the queue would give one up.
int SlotsFor(const FrameSetOptions& sets, bool lossless) {
  return lossless ? sets.queue : sets.queue + 4;
}

FrameSetOptions Sets(FrameSetOptions sets, bool lossless) {
  if (lossless) {
    sets.max_wait_ns = std::numeric_limits<std::int64_t>::max() / 2;
    sets.queue = FrameSetOptions::kMaxQueue;
  }
  return sets;
}

// The same record LastFrame keeps for a lone camera.
void Record(const dds::PoseSample& sample, LastFrame* f) {
  if (f->published == 0) f->first_publish_ns = MonotonicNs();
  f->recent_total_ms[f->published % LastFrame::kRecent] = sample.latency.total_ms;
  ++f->published;
  f->ok += sample.state == dds::TrackingState::kTracking;
  f->weak += sample.state == dds::TrackingState::kWeak;
  f->state = sample.state;
  f->total_ms = sample.latency.total_ms;
  f->inliers = sample.inliers;
}

}  // namespace

class RigTracker::Camera : public CorrespondenceSink {
 public:
  Camera(RigTracker* rig, std::uint8_t index, const RigCamera& given, std::size_t capacity,
         int slot_count)
      : rig_(rig),
        index_(index),
        parts(given),
        body_from_cam(given.cam_from_body.Inverse()),
        slots(static_cast<std::size_t>(slot_count)),
        free(static_cast<std::size_t>(slot_count)),
        filled(static_cast<std::size_t>(slot_count)) {
    for (std::uint32_t i = 0; i < static_cast<std::uint32_t>(slot_count); ++i) {
      slots[i].observations.reserve(capacity);
      slots[i].points.reserve(capacity);
      free.TryPush(i);
    }
  }

  // On the camera's locate thread.
  void OnLocated(const Frame& located, std::span<const BearingObservation> observations,
                 std::span<const Eigen::Vector3d> points) noexcept override {
    std::uint32_t i = 0;
    while (!free.TryPop(&i)) {
      // Lossless: the camera waits for the rig to solve a set (the others catch up).
      if (!rig_->lossless_ || rig_->stop_.load(std::memory_order_acquire)) {
        no_slot.fetch_add(1, std::memory_order_relaxed);
        return;
      }
      const std::uint32_t seen = free.Events();
      if (free.TryPop(&i)) break;
      free.Wait(seen);
    }
    Slot& s = slots[i];
    s.sequence = located.stamp.sequence;
    s.capture_realtime_ns = located.stamp.capture_realtime_ns;
    s.capture_monotonic_ns = located.stamp.capture_monotonic_ns;
    s.source_time_s = located.stamp.source_time_s;
    s.keypoints = located.result.keypoints;
    s.extract_ms = Ms(located.times.extract_end_ns - located.times.extract_start_ns);
    s.match_ms = static_cast<float>(located.result.timings.matching_ms);
    // Within the reserved capacity: assign copies without allocating.
    const std::size_t n = std::min({observations.size(), points.size(), s.observations.capacity()});
    s.observations.assign(observations.begin(), observations.begin() + static_cast<long>(n));
    s.points.assign(points.begin(), points.begin() + static_cast<long>(n));
    filled.TryPush(i);  // as many places as slots: never full
    rig_->arrived_.Signal();
  }

  void OnEnded() noexcept override {
    ended.store(true, std::memory_order_release);
    rig_->arrived_.Signal();
  }

  std::uint8_t index() const { return index_; }

 private:
  RigTracker* rig_;
  std::uint8_t index_;

 public:
  const RigCamera parts;
  const Rigid3 body_from_cam;
  std::vector<Slot> slots;
  SpscRing<std::uint32_t> free, filled;  // free: rig -> locate; filled: locate -> rig
  std::atomic<std::uint64_t> no_slot{0};
  std::atomic<bool> ended{false};
  bool end_told = false;  // to the assembler (the rig's thread)
  dds::PoseSample sample;
  LastFrame record;  // what `last` hands to the status
  LatestValue<LastFrame> last;
};

RigTracker::RigTracker(FrameSetOptions sets, const PoseEstimationOptions& pose,
                       std::vector<RigCamera> cameras, PoseOutput* body, std::size_t capacity,
                       bool lossless)
    : lossless_(lossless),
      assembler_(Sets(sets, lossless)),
      estimator_(
          pose,
          [&] {
            std::vector<Rigid3> cam_from_body;
            for (const RigCamera& c : cameras) cam_from_body.push_back(c.cam_from_body);
            return cam_from_body;
          }(),
          capacity * cameras.size()),
      body_(body) {
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    cameras_.push_back(std::make_unique<Camera>(this, static_cast<std::uint8_t>(i), cameras[i],
                                                capacity,
                                                SlotsFor(Sets(sets, lossless), lossless)));
  }
  observations_.reserve(capacity * cameras.size());
  camera_of_.reserve(capacity * cameras.size());
  points_.reserve(capacity * cameras.size());
}

RigTracker::~RigTracker() { Stop(); }

CorrespondenceSink* RigTracker::sink(std::size_t camera) { return cameras_[camera].get(); }

LatestValue<LastFrame>& RigTracker::camera_last(std::size_t camera) {
  return cameras_[camera]->last;
}

std::uint64_t RigTracker::dropped(std::size_t camera) const {
  return cameras_[camera]->no_slot.load(std::memory_order_relaxed);
}

void RigTracker::Start() {
  if (thread_.joinable()) return;
  thread_ = std::thread([this] { Loop(); });
}

void RigTracker::Stop() {
  if (!thread_.joinable()) return;
  stop_.store(true, std::memory_order_release);
  arrived_.Signal();
  for (auto& camera : cameras_) camera->free.Wake();  // a locate stage waiting for a slot
  thread_.join();
}

FrameSetCounters RigTracker::counters() {
  counters_.TakeNewest(&counters_read_);
  return counters_read_;
}

void RigTracker::Loop() {
  FrameSet set;
  while (true) {
    const std::uint32_t seen = arrived_.Events();
    const bool stopping = stop_.load(std::memory_order_acquire);
    const std::int64_t now = MonotonicNs();
    for (auto& camera : cameras_) {
      // Read before draining: every frame handed over before the end is then drained.
      const bool ended = camera->ended.load(std::memory_order_acquire);
      std::uint32_t slot = 0;
      while (camera->filled.TryPop(&slot)) {
        // Sets by the source's clock: a V4L2 buffer's capture instant, a replay's recorded
        // time, so that recordings made together replay together.
        const auto stamp =
            static_cast<std::int64_t>(std::llround(camera->slots[slot].source_time_s * 1e9));
        std::uint32_t evicted = 0;
        switch (assembler_.Add(camera->index(), stamp, slot, now, &evicted)) {
          case FrameSetAssembler::Added::kLate:
            camera->free.TryPush(slot);
            break;
          case FrameSetAssembler::Added::kEvicted:
            camera->free.TryPush(evicted);
            break;
          case FrameSetAssembler::Added::kQueued:
            break;
        }
      }
      if (ended && !camera->end_told) {
        assembler_.End(camera->index());
        camera->end_told = true;
      }
    }
    while (stopping ? assembler_.Flush(&set) : assembler_.Take(MonotonicNs(), &set)) {
      Solve(set);
      Publish(set);
      for (auto& camera : cameras_) {
        const std::uint32_t slot = set.slots[camera->index()];
        if (slot != FrameSet::kNoFrame) camera->free.TryPush(slot);
      }
      counters_.Publish(assembler_.counters());
    }
    if (stopping) return;
    // A set waiting for a camera is due at most max_wait after it opened: look again by then.
    arrived_.WaitFor(seen, 5'000'000);
  }
}

void RigTracker::Solve(const FrameSet& set) {
  const std::int64_t start = MonotonicNs();
  observations_.clear();
  camera_of_.clear();
  points_.clear();
  for (const auto& camera : cameras_) {
    const std::uint32_t slot = set.slots[camera->index()];
    if (slot == FrameSet::kNoFrame) continue;
    const Slot& s = camera->slots[slot];
    observations_.insert(observations_.end(), s.observations.begin(), s.observations.end());
    points_.insert(points_.end(), s.points.begin(), s.points.end());
    camera_of_.insert(camera_of_.end(), s.observations.size(), camera->index());
  }
  estimate_ = GeneralizedPoseEstimate{};
  if (observations_.size() >= 4) {
    estimator_.Estimate(observations_, camera_of_, points_, &estimate_);
  }
  solve_ms_ = static_cast<double>(MonotonicNs() - start) * 1e-6;
}

void RigTracker::Publish(const FrameSet& set) {
  const bool tracked = estimate_.verdict != PoseVerdict::kLost;
  const dds::TrackingState state = StateOf(estimate_.verdict);
  const Rigid3 world_from_body = estimate_.body_from_world.Inverse();
  // The set's timing: its first capture, its slowest extraction and matching.
  std::int64_t capture_realtime = std::numeric_limits<std::int64_t>::max();
  std::int64_t capture_monotonic = std::numeric_limits<std::int64_t>::max();
  float extract_ms = 0, match_ms = 0;
  int keypoints = 0;
  for (const auto& camera : cameras_) {
    const std::uint32_t slot = set.slots[camera->index()];
    if (slot == FrameSet::kNoFrame) continue;
    const Slot& s = camera->slots[slot];
    capture_realtime = std::min(capture_realtime, s.capture_realtime_ns);
    capture_monotonic = std::min(capture_monotonic, s.capture_monotonic_ns);
    extract_ms = std::max(extract_ms, s.extract_ms);
    match_ms = std::max(match_ms, s.match_ms);
    keypoints += s.keypoints;
  }
  dds::PoseSample& b = sample_;
  b.frame = assembler_.counters().sets - 1;
  b.stamp_ns = capture_realtime;
  b.source_time_s = static_cast<double>(set.stamp_ns) * 1e-9;
  b.state = state;
  b.world_from_cam = tracked ? world_from_body : Rigid3{};
  b.covariance = tracked ? WorldPoseCovariance(estimate_.body_from_world, estimate_.covariance)
                         : Matrix6d::Zero();
  b.inliers = estimate_.num_inliers;
  b.matches = static_cast<int>(observations_.size());
  b.keypoints = keypoints;
  b.rms_px = estimate_.rms_error_px;
  b.mode = 0;
  b.latency.queue_ms = 0;
  b.latency.extract_ms = extract_ms;
  b.latency.match_ms = match_ms;
  b.latency.pose_ms = static_cast<float>(solve_ms_);
  b.latency.total_ms = Ms(MonotonicNs() - capture_monotonic);
  body_->Publish(b);
  Record(b, &body_frame_);
  body_last_.Publish(body_frame_);

  // Each camera of the set: its pose from the body's, on its own topics, and the prediction of
  // its next frame.
  for (auto& camera : cameras_) {
    const std::uint32_t slot = set.slots[camera->index()];
    if (slot == FrameSet::kNoFrame) continue;
    const Slot& s = camera->slots[slot];
    dds::PoseSample& c = camera->sample;
    c = b;
    c.frame = s.sequence;
    c.stamp_ns = s.capture_realtime_ns;
    c.source_time_s = s.source_time_s;
    c.inliers = estimate_.camera_inliers[camera->index()];
    c.keypoints = s.keypoints;
    if (tracked) {
      const Rigid3 cam_from_world = camera->parts.cam_from_body * estimate_.body_from_world;
      c.world_from_cam = world_from_body * camera->body_from_cam;
      c.covariance = WorldPoseCovariance(
          cam_from_world,
          CameraCovarianceFromBody(camera->parts.cam_from_body, estimate_.covariance));
      if (camera->parts.locate != nullptr) {
        camera->parts.locate->FollowPose(s.source_time_s, cam_from_world);
      }
    }
    camera->parts.output->Publish(c);
    Record(c, &camera->record);
    camera->last.Publish(camera->record);
  }
}

}  // namespace sextant::daemon
