// Rig mode (docs/daemon.md, "Rig mode"): the cameras localized as one body. Each camera's
// pipeline runs as usual up to its locate stage, which hands every frame's 2D-3D
// correspondences to the rig (a CorrespondenceSink per camera); the rig's thread groups them
// into frame sets by capture time (FrameSetAssembler), solves one body pose over every camera's
// correspondences (GeneralizedPoseEstimator), publishes it on the rig's topics, publishes each
// camera's pose that follows from it on the camera's topics, and gives each camera's locate stage
// that pose to predict its next frame from. The per-frame path allocates nothing: slots,
// rings and the solver's buffers are sized at construction.
#pragma once

#include <atomic>
#include <memory>
#include <thread>
#include <vector>

#include "dds_sink.h"
#include "sextant/core/event_count.h"
#include "sextant/core/latest_value.h"
#include "sextant/dds/publisher.h"
#include "sextant/dds/samples.h"
#include "sextant/localize/generalized_pose.h"
#include "sextant/pipeline/frame_sets.h"
#include "sextant/pipeline/spsc_ring.h"
#include "sextant/pipeline/stages.h"

namespace sextant::daemon {

// Where the rig's poses go: the body's or a camera's DDS topics, a recorder in tests. Called on
// the rig's thread.
class PoseOutput {
 public:
  virtual ~PoseOutput() = default;
  virtual void Publish(const dds::PoseSample& sample) noexcept = 0;
};

// A DDS publisher's pose topics.
class PublisherOutput : public PoseOutput {
 public:
  explicit PublisherOutput(dds::Publisher* publisher) : publisher_(publisher) {}
  void Publish(const dds::PoseSample& sample) noexcept override {
    if (!publisher_->PublishPose(sample)) failures_.fetch_add(1, std::memory_order_relaxed);
  }
  std::uint64_t failures() const { return failures_.load(std::memory_order_relaxed); }

 private:
  dds::Publisher* publisher_;
  std::atomic<std::uint64_t> failures_{0};
};

struct RigCamera {
  PoseOutput* output = nullptr;   // the camera's topics
  LocateStage* locate = nullptr;  // fed the camera's pose from the body's (none: not fed)
  Rigid3 cam_from_body;           // its mounting (camera_in_base inverted)
};

class RigTracker {
 public:
  // `capacity`: correspondences per camera and frame (the pipeline's max_keypoints).
  // `lossless` (every camera's pipeline lossless: replays at max): every frame is kept and
  // every set waits for each camera until its frame or its end, so that a camera that runs
  // ahead waits for the others (back-pressure into its locate stage) instead of being solved
  // alone; sets.max_wait_ns and sets.queue are then not used.
  RigTracker(FrameSetOptions sets, const PoseEstimationOptions& pose,
             std::vector<RigCamera> cameras, PoseOutput* body, std::size_t capacity, bool lossless);
  ~RigTracker();  // Stop()s
  RigTracker(const RigTracker&) = delete;
  RigTracker& operator=(const RigTracker&) = delete;

  // Camera i's locate stage hands its frames here (before the pipelines start).
  CorrespondenceSink* sink(std::size_t camera);
  void Start();
  // After the cameras' pipelines stopped: the frames still waiting are solved, then the thread
  // ends.
  void Stop();

  // What the status report needs: the body's last frame set, and each camera's share in them.
  LatestValue<LastFrame>& body_last() { return body_last_; }
  LatestValue<LastFrame>& camera_last(std::size_t camera);
  // Frame sets so far, and each camera's missing and late frames (one thread: the status's).
  FrameSetCounters counters();
  // Frames a camera handed over with no free slot (the rig's thread behind).
  std::uint64_t dropped(std::size_t camera) const;

 private:
  // One camera's frame as the rig keeps it.
  struct Slot {
    std::uint64_t sequence = 0;
    std::int64_t capture_realtime_ns = 0, capture_monotonic_ns = 0;
    double source_time_s = 0;
    int keypoints = 0;
    float extract_ms = 0, match_ms = 0;
    std::vector<BearingObservation> observations;
    std::vector<Eigen::Vector3d> points;
  };
  class Camera;
  void Loop();
  void Solve(const FrameSet& set);
  void Publish(const FrameSet& set);

  const bool lossless_;
  FrameSetAssembler assembler_;
  GeneralizedPoseEstimator estimator_;
  std::vector<std::unique_ptr<Camera>> cameras_;
  PoseOutput* body_;
  EventCount arrived_;
  std::atomic<bool> stop_{false};
  // The pooled correspondences of one set, and the estimate.
  std::vector<BearingObservation> observations_;
  std::vector<std::uint8_t> camera_of_;
  std::vector<Eigen::Vector3d> points_;
  GeneralizedPoseEstimate estimate_;
  double solve_ms_ = 0;
  dds::PoseSample sample_;
  LastFrame body_frame_;
  LatestValue<LastFrame> body_last_;
  LatestValue<FrameSetCounters> counters_;
  FrameSetCounters counters_read_;  // the status thread's copy
  std::thread thread_;
};

}  // namespace sextant::daemon
