// The offline 3D keypoint detector of Lin et al. 2013 (Fig. 1, eq. 1-2), with the choices the
// paper leaves open made explicit as options (docs/map-builder.md explains each default).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "sextant/features/extractor.h"
#include "sextant/map/keypoint_map.h"
#include "sextant/sfm/model_statistics.h"
#include "sextant/sfm/reconstruction.h"

namespace sextant {

// How SIFT's several keypoints at one position (one per dominant orientation) count in Fig. 1's
// "exactly one keypoint within th_d".
enum class DuplicateRule {
  kLiteral,            // each keypoint counts: duplicates make the projection ambiguous
  kMergeSamePosition,  // keypoints at the same position are one detection
};

struct MapBuilderOptions {
  // Fig. 1, line 9: a projection corresponds to a 2D keypoint when exactly one lies closer than
  // th_d pixels. With th_d_from_model (the default) the radius follows the model's own accuracy,
  // max(th_d, th_d_error_factor x its median reprojection error), at most th_d_max: a model
  // triangulated from given poses reprojects within 1-2 px, where 1.5 px finds few unique
  // detections. Without a measurable model (no tracks) th_d is used as given.
  // (Chosen by held-out localization on stills and video, docs/map-builder.md.)
  double th_d = 1.5;
  bool th_d_from_model = true;
  double th_d_error_factor = 3.0;
  double th_d_max = 6.0;
  // Fig. 1, line 17: a point is a 3D keypoint when n_i2 > th_v.
  int th_v = 1;
  // Beyond the paper: also require n_i2 >= min_detection_ratio * n_i1, i.e. that the point be
  // detected in that share of the training images it projects into, so that the rule scales
  // with the number of training images. 0 disables.
  double min_detection_ratio = 0.3;
  // Eq. (1): a view counts only when the angle between the point's normal and the direction
  // from the point to the camera centre is below this (degrees). Needs normals.
  double max_view_angle_deg = 60.0;
  bool back_face_culling = true;
  DuplicateRule duplicates = DuplicateRule::kMergeSamePosition;
  double same_position_px = 0.01;  // keypoints closer than this are at "the same position"
  // Beyond the paper: a point hidden behind other points of the cloud does not count as visible
  // (a z-buffer of the whole cloud on a grid of occlusion_cell_px cells).
  bool occlusion_test = false;
  double occlusion_cell_px = 4.0;
  double occlusion_depth_tolerance = 0.02;  // relative: hidden when depth > (1 + tol) * nearest
  // Beyond the paper: every view's descriptor is kept (kAll), not their mean (eq. 2). Video
  // sees a point from many viewpoints, and the mean of descriptors that differ blurs them: on the
  // kitchen video the held-out registration went from 84 to 100 of 100 (docs/map-builder.md),
  // while the stills did not change.
  DescriptorAggregation aggregation = DescriptorAggregation::kAll;
  // Beyond the paper: each kept point is re-triangulated from the extractor's own keypoints of
  // it (the ones its descriptors come from), when they see it from at least
  // refine_min_angle_deg apart and all fit within th_d (docs/map-builder.md).
  bool refine_points = false;
  double refine_min_angle_deg = 1.5;
  // Training images left out (names as in the model); their observations leave the tracks, and
  // points that fewer than two remaining images observed, or that none sees, are dropped.
  std::vector<std::string> exclude_images;
  int num_threads = 0;  // 0: one per core
  bool show_progress = true;
  // The KD-trees that global matching searches, stored in the map so that loading indexes it.
  bool build_forest = true;
  ForestOptions forest;
  // Also gather what the report needs (Fig. 3, 4, 6): n_i2 for every radius in report_radii.
  bool collect_report = false;
  std::vector<double> report_radii = {5, 3, 1, 0.7, 0.5};

  void Check() const;  // throws InputError naming the option
  // The paper's exact rule and values: literal count, th_d 5, th_v 7, mean descriptor.
  static MapBuilderOptions Paper();
};

// The th_d that a build of this model uses (see MapBuilderOptions::th_d_from_model).
double MatchRadiusFor(const MapBuilderOptions& options, const ModelStatistics& model);

// What the report and the notes need, beyond the map itself.
struct BuildStatistics {
  ModelStatistics model;  // the input's own accuracy and tracks
  double th_d = 0;        // the radius used
  std::size_t points_in = 0;
  std::size_t training_images = 0;
  std::vector<std::string> image_names;
  std::vector<std::uint16_t> num_visible;  // n_i1 per point considered
  // n_i2 per point for each report radius (same order as report_radii), with the build's rule.
  std::vector<double> report_radii;
  std::vector<std::vector<std::uint16_t>> num_detected_by_radius;
  // Per training image: points projected into it, and for each report radius the points that
  // appear there as a 2D keypoint (is2DKeypoint), split by n_i2 <= 6 and n_i2 > 6 (Fig. 6).
  std::vector<std::uint32_t> projected_per_image;
  std::vector<std::vector<std::uint32_t>> detected_low_per_image;   // [radius][image]
  std::vector<std::vector<std::uint32_t>> detected_high_per_image;  // [radius][image]
  std::vector<std::uint32_t> keypoints_per_image;                   // SIFT keypoints found
  double seconds_total = 0;                                         // wall time of the build
  double cpu_seconds_extraction = 0;  // feature extraction, summed over threads
  double seconds_per_image = 0;       // wall time / images
};

// Warnings a build deserves (a tiny share of the points kept, a model far less accurate than
// th_d allows), one sentence each; empty when all is well.
std::vector<std::string> BuildWarnings(const BuildStatistics& statistics,
                                       std::size_t keypoints_kept);

struct MapBuildResult {
  KeypointMap map;
  BuildStatistics statistics;
};

// Gives the features of one training image (thread-safe: called from several threads).
using FeatureSource = std::function<void(const Image& image, const Camera& camera, Features* out)>;

// Fig. 1 over the reconstruction's images with the features that `features_of` gives.
MapBuildResult BuildKeypointMap(const Reconstruction& reconstruction,
                                const FeatureSource& features_of, const ExtractorInfo& extractor,
                                const MapBuilderOptions& options);

// Builds the map from a reconstruction whose images live in image_dir. Throws InputError for a
// missing or unreadable image (before any heavy work starts for a missing one).
MapBuildResult BuildKeypointMap(const Reconstruction& reconstruction,
                                const std::filesystem::path& image_dir,
                                const MapBuilderOptions& options,
                                const ExtractorOptions& extractor_options);

}  // namespace sextant
