#include "sextant/localize/localizer.h"

#include <fmt/format.h>

#include <chrono>

#include "sextant/core/error.h"

namespace sextant {
namespace {

double MillisecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

}  // namespace

void LocalizerOptions::Check() const {
  extractor.Check();
  matcher.Check();
  pose.Check();
}

Localizer::Localizer(std::shared_ptr<const KeypointMap> map, const LocalizerOptions& options)
    : map_(std::move(map)),
      options_(options),
      extractor_(CreateFeatureExtractor(options.extractor)),
      matcher_(*map_, options.matcher),
      estimator_(options.pose, 1 << 14) {
  const ExtractorInfo mine = extractor_->Info();
  if (!(map_->extractor == mine)) {
    throw InputError(fmt::format("the map was built with {} but this localizer extracts {}",
                                 map_->extractor.ToString(), mine.ToString()));
  }
}

LocalizationResult Localizer::Localize(const cv::Mat& gray, const Camera& camera) {
  const auto start = std::chrono::steady_clock::now();
  extractor_->Extract(gray, &features_);
  const double extraction_ms = MillisecondsSince(start);
  LocalizationResult result = LocalizeFeatures(features_, camera);
  result.timings.extraction_ms = extraction_ms;
  return result;
}

LocalizationResult Localizer::LocalizeFeatures(const Features& features, const Camera& camera) {
  LocalizationResult result;
  result.keypoints = static_cast<int>(features.size());
  auto start = std::chrono::steady_clock::now();
  matcher_.Match(features, &matches_);
  result.timings.matching_ms = MillisecondsSince(start);
  result.matches = static_cast<int>(matches_.size());

  start = std::chrono::steady_clock::now();
  normalized_.clear();
  points_.clear();
  for (const Match2D3D& m : matches_) {
    const Keypoint& k = features.keypoints[m.query];
    normalized_.push_back(camera.NormalizedFromImage({k.x, k.y}));
    points_.push_back(map_->positions[m.keypoint]);
  }
  if (matches_.size() < 4) {
    result.failure = "fewer than 4 matches";
  } else if (!estimator_.Estimate(normalized_, points_, camera.fx, camera.fy, &result.pose)) {
    result.failure = "no pose with enough inliers";
  }
  result.timings.pose_ms = MillisecondsSince(start);
  return result;
}

}  // namespace sextant
