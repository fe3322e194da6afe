// The pipeline's stages as plain classes: each processes one frame per call, with no threads
// of its own, so tests drive them directly and the pipeline only moves frames between them.
// Process() never throws: a failure is recorded in the frame.
#pragma once

#include <atomic>
#include <memory>
#include <optional>
#include <vector>

#include "sextant/core/camera.h"
#include "sextant/core/latest_value.h"
#include "sextant/core/rigid3.h"
#include "sextant/features/extractor.h"
#include "sextant/localize/localizer.h"
#include "sextant/pipeline/frame.h"

namespace sextant {

class ExtractStage {
 public:
  explicit ExtractStage(std::unique_ptr<FeatureExtractor> extractor);
  void Process(Frame* frame) noexcept;
  ExtractorInfo Info() const { return extractor_->Info(); }

 private:
  std::unique_ptr<FeatureExtractor> extractor_;
};

// One extract stage per worker, each with an extractor of its own (they keep per-image
// buffers) using `threads` threads on a frame.
std::vector<std::unique_ptr<ExtractStage>> MakeExtractStages(ExtractorOptions options, int workers,
                                                             int threads);

struct TrackingOptions {
  // Guided matching from a constant-velocity prediction of the last poses; off: from the last
  // pose as it was.
  bool constant_velocity = true;
  // No prediction across a gap longer than this (seconds of capture time): global matching.
  double max_prediction_gap_s = 0.5;
  // Guided search radius around the projections of an initial pose (OfferPrior): a user's
  // pose is coarser than the last tracked one (3 cm at 0.5 m is already ~30 px at 640x480).
  double initial_pose_window_px = 80;
  // After lost frames (within max_prediction_gap_s of the last tracked pose): the guided search
  // radius around the track's extrapolation, before global matching on the same frame. A fast
  // turn that blurred a frame or two leaves the prediction tens of pixels off, and a frame that
  // is still partly blurred finds more matches near its projections than against the whole map.
  // 0: straight to global matching after a lost frame.
  double recovery_window_px = 60;
  void Check() const;
};

// Predicts the next cam_from_world from the last two tracked poses.
class MotionModel {
 public:
  explicit MotionModel(const TrackingOptions& options) : options_(options) {}
  // Records a tracked pose at capture time t (seconds), or a lost frame. A lost frame keeps the
  // track: the next prediction extrapolates it across the gap.
  void Update(double t, const Rigid3* cam_from_world);
  // A better pose for time t from elsewhere (a rig's body pose): replaces the record at t, or
  // is recorded as a new one when t is later.
  void Correct(double t, const Rigid3& cam_from_world);
  // The prediction for time t, or nothing (no recent pose).
  std::optional<Rigid3> Predict(double t) const;
  // Frames lost since the last tracked pose (0 while tracking).
  int lost() const { return lost_; }
  void Reset() { count_ = lost_ = 0; }

 private:
  TrackingOptions options_;
  Rigid3 last_, previous_;
  double last_t_ = 0, previous_t_ = 0;
  int count_ = 0;  // tracked poses on record, up to 2
  int lost_ = 0;
};

// What a rig takes from each of its cameras' locate stages: a frame's 2D-3D correspondences,
// handed over on the locate thread while the localizer still holds them. Must not block,
// allocate or throw.
class CorrespondenceSink {
 public:
  virtual ~CorrespondenceSink() = default;
  virtual void OnLocated(const Frame& frame, std::span<const BearingObservation> observations,
                         std::span<const Eigen::Vector3d> points) noexcept = 0;
  // The locate stage has taken its last frame (the source ended, or the pipeline stops).
  virtual void OnEnded() noexcept {}
};

// Matching and pose estimation: the two are one stage because guided matching takes ~0.5 ms and
// the pose ~0.7 ms at 640x480 (bench_localize_steps), far below extraction; splitting them would
// only add a hand-over. The prediction from the last pose stays inside the stage.
class LocateStage {
 public:
  LocateStage(std::unique_ptr<Localizer> localizer, const Camera& camera,
              const TrackingOptions& tracking);
  ~LocateStage();
  void Process(Frame* frame) noexcept;

  // A localizer on its way in or out of the stage. The same object carries the new localizer
  // in and the replaced one back out, so that the swap neither allocates nor frees.
  struct LocalizerSwap {
    std::unique_ptr<Localizer> localizer;
    std::uint64_t generation = 0;  // the caller's number for the map, see active_generation()
  };

  // Any thread but the stage's: hands over a localizer for a new map. The stage swaps it in
  // before one of its next frames, so no frame is lost or sees half a map. A swap still
  // pending (no frame has come since) is replaced and returned, for the caller to free.
  std::unique_ptr<LocalizerSwap> OfferLocalizer(std::unique_ptr<LocalizerSwap> swap);
  // Any thread but the stage's: the localizer replaced by the last swap, for the caller to free
  // off the hot path. Until it is taken, the stage takes no further swap.
  std::unique_ptr<LocalizerSwap> TakeRetired();
  // One thread but the stage's (the daemon's main loop): a pose prior (an initial pose from
  // the user) that the next frame's matching is guided by, in place of the motion model's
  // prediction. A prior from a user overrides tracking: the track may be on the wrong copy of
  // a repeated structure.
  void OfferPrior(const Rigid3& cam_from_world) { prior_.Publish(cam_from_world); }
  // Priors taken into a frame so far.
  std::uint64_t priors_used() const { return priors_used_.load(std::memory_order_acquire); }
  // Before Start: every frame's correspondences also go to `sink` (a rig).
  void SetCorrespondenceSink(CorrespondenceSink* sink) { correspondences_ = sink; }
  // The pipeline's: no frame comes after this call.
  void Ended() noexcept {
    if (correspondences_ != nullptr) correspondences_->OnEnded();
  }
  // One thread but the stage's (a rig's): the camera's pose at source time t from the rig's
  // body pose; the next frames are predicted from it rather than from the camera's own.
  void FollowPose(double t, const Rigid3& cam_from_world) {
    followed_.Publish({t, cam_from_world});
  }

  // How many swaps have happened, and the generation of the localizer now in use (0: the
  // first).
  std::uint64_t swaps() const { return swaps_.load(std::memory_order_acquire); }
  std::uint64_t active_generation() const {
    return active_generation_.load(std::memory_order_acquire);
  }
  const Localizer& localizer() const { return *localizer_; }

 private:
  std::unique_ptr<Localizer> localizer_;
  Camera camera_;
  TrackingOptions tracking_;
  MotionModel motion_;
  std::atomic<LocalizerSwap*> pending_{nullptr};
  std::atomic<LocalizerSwap*> retired_{nullptr};
  std::atomic<std::uint64_t> swaps_{0};
  std::atomic<std::uint64_t> active_generation_{0};
  LatestValue<Rigid3> prior_;
  std::atomic<std::uint64_t> priors_used_{0};
  CorrespondenceSink* correspondences_ = nullptr;
  struct TimedPose {
    double t = 0;
    Rigid3 cam_from_world;
  };
  LatestValue<TimedPose> followed_;
};

// Where finished frames go (the DDS writers in the daemon, a recorder in tests). Called on the
// publish thread for every frame, tracked or not, in order.
class PoseSink {
 public:
  virtual ~PoseSink() = default;
  virtual void Publish(const Frame& frame) noexcept = 0;
};

}  // namespace sextant
