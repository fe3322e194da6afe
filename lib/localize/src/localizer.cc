#include "sextant/localize/localizer.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <string>
#include <utility>

#include "sextant/core/error.h"

namespace sextant {
namespace {

double MillisecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

}  // namespace

void LocalizerOptions::Check() const {
  try {
    extractor.Check();
  } catch (const InputError& e) {
    throw InputError(std::string("extractor.") + e.what());  // this struct's field
  }
  matcher.Check();
  pose.Check();
}

PoseEstimationOptions PoseOptionsForMap(const LocalizerOptions& options, const KeypointMap& map) {
  PoseEstimationOptions pose = options.pose;
  if (map.observation_rms_px > 0) {
    pose.max_rms_ok_px =
        std::max(pose.max_rms_ok_px, pose.rms_ok_per_map_error * map.observation_rms_px);
  }
  return pose;
}

Localizer::Localizer(std::shared_ptr<const KeypointMap> map, const LocalizerOptions& options)
    : map_(std::move(map)),
      options_(options),
      extractor_(CreateFeatureExtractor(options.extractor)),
      matcher_(*map_, options.matcher),
      estimator_(PoseOptionsForMap(options, *map_), 1 << 14) {
  const ExtractorInfo mine = extractor_->Info();
  if (!DescriptorsComparable(map_->extractor, mine)) {
    throw InputError(fmt::format("the map was built with {} but this localizer extracts {}",
                                 map_->extractor.ToString(), mine.ToString()));
  }
}

void Localizer::Reserve(std::size_t max_keypoints, const Camera& camera) {
  matches_.reserve(max_keypoints);
  observations_.reserve(max_keypoints);
  points_.reserve(max_keypoints);
  matcher_.Reserve(max_keypoints, camera);
  domain_.Of(camera);
}

std::string_view MatchingModeName(MatchingMode mode) {
  return mode == MatchingMode::kGuided ? "guided" : "global";
}

LocalizationResult Localizer::Localize(const cv::Mat& gray, const Camera& camera,
                                       const Rigid3* predicted) {
  const auto start = std::chrono::steady_clock::now();
  extractor_->Extract(gray, &features_);
  const double extraction_ms = MillisecondsSince(start);
  LocalizationResult result = LocalizeFeatures(features_, camera, predicted);
  result.timings.extraction_ms = extraction_ms;
  return result;
}

LocalizationResult Localizer::LocalizeFeatures(const Features& features, const Camera& camera,
                                               const Rigid3* predicted, double guided_window_px) {
  LocalizationResult result;
  result.keypoints = static_cast<int>(features.size());
  if (predicted != nullptr) {
    const auto start = std::chrono::steady_clock::now();
    if (guided_window_px > 0) {
      matcher_.MatchGuided(features, camera, *predicted, guided_window_px,
                           options_.matcher.guided_ratio, &matches_);
    } else {
      matcher_.MatchGuided(features, camera, *predicted, &matches_);
    }
    result.timings.matching_ms = MillisecondsSince(start);
    result.mode = MatchingMode::kGuided;
    Solve(features, camera, &result, options_.pose.guided_min_inlier_ratio);
    if (result.pose.verdict != PoseVerdict::kLost) {
      Rematch(features, camera, &result);
      return result;
    }
  }
  // Global matching: no prior, or the guided pose was lost (relocalization).
  const auto start = std::chrono::steady_clock::now();
  matcher_.Match(features, &matches_);
  result.timings.matching_ms += MillisecondsSince(start);
  result.mode = MatchingMode::kGlobal;
  Solve(features, camera, &result);
  if (result.pose.verdict != PoseVerdict::kLost) Rematch(features, camera, &result);
  return result;
}

void Localizer::Rematch(const Features& features, const Camera& camera,
                        LocalizationResult* result) {
  if (!options_.rematch) return;
  const auto start = std::chrono::steady_clock::now();
  // Matches made with a pose are near their projections: a small window with a looser ratio
  // finds the correct matches that the whole-map ratio test or the wide guided window rejected.
  matcher_.MatchGuided(features, camera, result->pose.cam_from_world,
                       options_.matcher.rematch_window_px, options_.matcher.rematch_ratio,
                       &matches_);
  result->timings.matching_ms += MillisecondsSince(start);
  if (static_cast<int>(matches_.size()) <= result->pose.num_inliers) return;
  LocalizationResult again = *result;
  Solve(features, camera, &again);
  if (again.pose.verdict != PoseVerdict::kLost &&
      again.pose.num_inliers > result->pose.num_inliers) {
    again.rematched = true;
    *result = again;
  } else {
    result->timings.pose_ms = again.timings.pose_ms;
  }
}

void Localizer::Solve(const Features& features, const Camera& camera, LocalizationResult* result,
                      double min_inlier_ratio) {
  const auto start = std::chrono::steady_clock::now();
  result->matches = static_cast<int>(matches_.size());
  result->failure = "";
  observations_.clear();
  points_.clear();
  const CameraDomain& domain = domain_.Of(camera);
  BearingObservation observation;
  for (const Match2D3D& m : matches_) {
    const Keypoint& k = features.keypoints[m.query];
    // A keypoint beyond the lens model's domain has no ray (a calibration that does not reach
    // the image's corners).
    if (!ObservePixel(camera, domain, {k.x, k.y}, &observation)) continue;
    observations_.push_back(observation);
    points_.push_back(map_->positions[m.keypoint]);
  }
  if (observations_.size() < 4) {
    result->pose = PoseEstimate{};
    result->failure = "fewer than 4 matches";
  } else if (!estimator_.Estimate(observations_, points_, &result->pose, nullptr,
                                  min_inlier_ratio)) {
    result->failure = "no pose with enough inliers";
  }
  result->timings.pose_ms += MillisecondsSince(start);
}

}  // namespace sextant
