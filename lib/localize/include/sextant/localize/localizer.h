// Image in, camera pose out: SIFT, matching against the map, RANSAC PnP with refinement. The
// same class serves `sextant locate`, `sextant eval` and the daemon, so what is measured
// offline is what runs online.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "sextant/core/camera.h"
#include "sextant/features/extractor.h"
#include "sextant/localize/absolute_pose.h"
#include "sextant/localize/matcher.h"
#include "sextant/map/keypoint_map.h"

namespace sextant {

struct LocalizerOptions {
  // The map's extractor (ExtractorOptionsFromInfo), or one whose descriptors compare with it
  // (DescriptorsComparable: a tracker at first octave 0 against a map built at -1).
  ExtractorOptions extractor;
  MatcherOptions matcher;
  PoseEstimationOptions pose;
  // After a pose is found, re-match near the map's projections by that pose
  // (matcher.rematch_window_px, rematch_ratio) and estimate again on the larger set; kept when
  // it has more inliers (docs/localization.md).
  bool rematch = true;
  void Check() const;
};

// The pose options a localizer uses with this map (the verdict threshold above applied).
PoseEstimationOptions PoseOptionsForMap(const LocalizerOptions& options, const KeypointMap& map);

struct LocalizationTimings {
  double extraction_ms = 0;
  double matching_ms = 0;
  double pose_ms = 0;
};

// Which matching produced a pose.
enum class MatchingMode : std::uint8_t {
  kGlobal,  // against the whole map (first frame, relocalization after a lost track)
  kGuided,  // near the projections of the map by a predicted pose
};
std::string_view MatchingModeName(MatchingMode mode);

struct LocalizationResult {
  PoseEstimate pose;
  MatchingMode mode = MatchingMode::kGlobal;
  int keypoints = 0;       // query keypoints
  int matches = 0;         // 2D-3D matches passed to RANSAC (the re-matched ones when rematched)
  bool rematched = false;  // the pose comes from re-matching with a first pose
  LocalizationTimings timings;
  const char* failure = "";  // why the pose is lost, empty otherwise
};

class Localizer {
 public:
  // Throws InputError when the map's extractor differs from options.extractor's beyond
  // DescriptorsComparable: descriptors of different extractors do not compare.
  Localizer(std::shared_ptr<const KeypointMap> map, const LocalizerOptions& options);

  // With a predicted pose (the last one, or a constant-velocity prediction), matching is guided
  // by it; when the guided pose is lost, global matching relocalizes.
  LocalizationResult Localize(const cv::Mat& gray, const Camera& camera,
                              const Rigid3* predicted = nullptr);
  // With features already extracted (their keypoints in the image of `camera`). A positive
  // `guided_window_px` widens (or narrows) the guided search around the prediction for this
  // frame, for a prior less certain than the last pose (a user's initial pose).
  LocalizationResult LocalizeFeatures(const Features& features, const Camera& camera,
                                      const Rigid3* predicted = nullptr,
                                      double guided_window_px = 0);

  // Sizes the per-frame buffers for up to `max_keypoints` query keypoints in images of
  // `camera`: a localizer built off the hot path (a map reload) then neither allocates nor frees
  // on its first frames.
  void Reserve(std::size_t max_keypoints, const Camera& camera);

  // The 2D-3D correspondences of the last frame's last pose estimate (the re-matched ones when
  // a re-match was tried), valid until the next call: what a rig pools across its cameras.
  std::span<const BearingObservation> last_observations() const { return observations_; }
  std::span<const Eigen::Vector3d> last_points() const { return points_; }

  const KeypointMap& map() const { return *map_; }
  const DescriptorMatcher& matcher() const { return matcher_; }
  // The options in force: the map's error level applied to the verdict.
  const PoseEstimationOptions& pose_options() const { return estimator_.options(); }

 private:
  // `min_inlier_ratio`: AbsolutePoseEstimator::Estimate's (the guided attempt's cap).
  void Solve(const Features& features, const Camera& camera, LocalizationResult* result,
             double min_inlier_ratio = 0);
  void Rematch(const Features& features, const Camera& camera, LocalizationResult* result);

  std::shared_ptr<const KeypointMap> map_;
  LocalizerOptions options_;
  std::unique_ptr<FeatureExtractor> extractor_;
  DescriptorMatcher matcher_;
  AbsolutePoseEstimator estimator_;
  Features features_;
  std::vector<Match2D3D> matches_;
  std::vector<BearingObservation> observations_;
  std::vector<Eigen::Vector3d> points_;
  CameraDomainCache domain_;
};

}  // namespace sextant
