#include "sextant/pipeline/stages.h"

#include <cmath>
#include <utility>

#include "sextant/core/error.h"

namespace sextant {

ExtractStage::ExtractStage(std::unique_ptr<FeatureExtractor> extractor)
    : extractor_(std::move(extractor)) {}

void ExtractStage::Process(Frame* frame) noexcept {
  frame->times.extract_start_ns = MonotonicNs();
  frame->extraction_failed = false;
  try {
    extractor_->Extract(frame->gray, &frame->features);
  } catch (...) {
    // Only a broken image gets here (OpenCV asserts); the frame goes on as lost.
    frame->features.Clear();
    frame->extraction_failed = true;
  }
  frame->times.extract_end_ns = MonotonicNs();
}

std::vector<std::unique_ptr<ExtractStage>> MakeExtractStages(ExtractorOptions options, int workers,
                                                             int threads) {
  options.sextant_sift.threads = threads;
  std::vector<std::unique_ptr<ExtractStage>> stages;
  for (int i = 0; i < workers; ++i) {
    stages.push_back(std::make_unique<ExtractStage>(CreateFeatureExtractor(options)));
  }
  return stages;
}

void TrackingOptions::Check() const {
  if (!(max_prediction_gap_s > 0 && max_prediction_gap_s <= 60)) {
    throw InputError("max_prediction_gap_s must be in (0, 60]");
  }
  if (!(initial_pose_window_px >= 1 && initial_pose_window_px <= 1000)) {
    throw InputError("initial_pose_window_px must be in [1, 1000]");
  }
  if (!(recovery_window_px == 0 || (recovery_window_px >= 1 && recovery_window_px <= 1000))) {
    throw InputError("recovery_window_px must be 0 (off) or in [1, 1000]");
  }
}

void MotionModel::Update(double t, const Rigid3* cam_from_world) {
  if (cam_from_world == nullptr) {
    if (count_ > 0) ++lost_;
    return;
  }
  lost_ = 0;
  previous_ = last_;
  previous_t_ = last_t_;
  last_ = *cam_from_world;
  last_t_ = t;
  count_ = count_ < 2 ? count_ + 1 : 2;
}

void MotionModel::Correct(double t, const Rigid3& cam_from_world) {
  if (count_ > 0 && t == last_t_) {
    last_ = cam_from_world;
    return;
  }
  if (count_ == 0 || t > last_t_) Update(t, &cam_from_world);
}

std::optional<Rigid3> MotionModel::Predict(double t) const {
  if (count_ == 0 || !(t - last_t_ <= options_.max_prediction_gap_s)) return std::nullopt;
  const double step = last_t_ - previous_t_;
  if (!options_.constant_velocity || count_ < 2 || !(step > 1e-6)) return last_;
  // The motion from the previous pose to the last, scaled to the time ahead and applied again
  // (on the left: in the camera frame).
  const Rigid3 delta = last_ * previous_.Inverse();
  const double s = (t - last_t_) / step;
  const Eigen::AngleAxisd rotation(delta.rotation);
  const Eigen::Quaterniond scaled(Eigen::AngleAxisd(rotation.angle() * s, rotation.axis()));
  const Rigid3 ahead{scaled, delta.translation * s};
  return ahead * last_;
}

LocateStage::LocateStage(std::unique_ptr<Localizer> localizer, const Camera& camera,
                         const TrackingOptions& tracking)
    : localizer_(std::move(localizer)), camera_(camera), tracking_(tracking), motion_(tracking) {
  tracking.Check();
}

LocateStage::~LocateStage() {
  delete pending_.exchange(nullptr);
  delete retired_.exchange(nullptr);
}

std::unique_ptr<LocateStage::LocalizerSwap> LocateStage::OfferLocalizer(
    std::unique_ptr<LocalizerSwap> swap) {
  return std::unique_ptr<LocalizerSwap>(
      pending_.exchange(swap.release(), std::memory_order_acq_rel));
}

std::unique_ptr<LocateStage::LocalizerSwap> LocateStage::TakeRetired() {
  return std::unique_ptr<LocalizerSwap>(retired_.exchange(nullptr, std::memory_order_acq_rel));
}

void LocateStage::Process(Frame* frame) noexcept {
  frame->times.locate_start_ns = MonotonicNs();
  // Only once the last replaced localizer has been taken: the stage never frees one itself.
  if (retired_.load(std::memory_order_acquire) == nullptr) {
    if (LocalizerSwap* swap = pending_.exchange(nullptr, std::memory_order_acq_rel)) {
      std::swap(localizer_, swap->localizer);
      active_generation_.store(swap->generation, std::memory_order_release);
      retired_.store(swap, std::memory_order_release);
      motion_.Reset();  // a new map may have a new frame of reference
      swaps_.fetch_add(1, std::memory_order_acq_rel);
    }
  }
  const double t = frame->stamp.source_time_s;
  LocalizationResult& result = frame->result;
  bool localized = false;  // the localizer holds this frame's correspondences
  if (frame->extraction_failed) {
    result = LocalizationResult{};
    result.failure = "feature extraction failed";
  } else {
    try {
      TimedPose followed;
      if (followed_.TakeNewest(&followed)) motion_.Correct(followed.t, followed.cam_from_world);
      std::optional<Rigid3> predicted = motion_.Predict(t);
      double window_px = 0;  // the matcher's own
      if (predicted && motion_.lost() > 0) {
        if (tracking_.recovery_window_px > 0) {
          window_px = tracking_.recovery_window_px;
        } else {
          predicted.reset();
        }
      }
      Rigid3 prior;
      if (prior_.TakeNewest(&prior)) {
        predicted = prior;
        window_px = tracking_.initial_pose_window_px;
        motion_.Reset();  // the old track must not pull the next prediction back
        priors_used_.fetch_add(1, std::memory_order_acq_rel);
      }
      result = localizer_->LocalizeFeatures(frame->features, camera_,
                                            predicted ? &*predicted : nullptr, window_px);
      localized = true;
    } catch (...) {
      result = LocalizationResult{};
      result.failure = "localization failed";
    }
  }
  const bool tracked = result.pose.verdict != PoseVerdict::kLost;
  // In a rig the body pose (FollowPose) stands in for a camera that lost its own.
  if (tracked || correspondences_ == nullptr) {
    motion_.Update(t, tracked ? &result.pose.cam_from_world : nullptr);
  }
  if (correspondences_ != nullptr) {
    if (localized) {
      correspondences_->OnLocated(*frame, localizer_->last_observations(),
                                  localizer_->last_points());
    } else {
      correspondences_->OnLocated(*frame, {}, {});
    }
  }
  frame->times.locate_end_ns = MonotonicNs();
}

}  // namespace sextant
