#include "sextant/map_builder/builder.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <mutex>
#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>
#include <set>

#include "descriptor_aggregation.h"
#include "point_refinement.h"
#include "sextant/core/error.h"
#include "sextant/core/parallel.h"
#include "sextant/image/gray_decoder.h"
#include "view_matching.h"

namespace sextant {

namespace {

// `o` holds the radius used; `th_d_floor` is the one given, the floor of the model's rule.
nlohmann::json OptionsJson(const MapBuilderOptions& o, double th_d_floor, const Reconstruction& rec,
                           std::size_t training_images, const ModelStatistics& model) {
  return {
      {"th_d", o.th_d},
      {"th_d_rule", o.th_d_from_model && model.HasReprojection()
                        ? fmt::format("max({:g}, {:g} x model median error), at most {:g}",
                                      th_d_floor, o.th_d_error_factor, o.th_d_max)
                        : std::string("given")},
      {"model",
       {{"reprojection_median_px", model.reprojection_median_px},
        {"reprojection_mean_px", model.reprojection_mean_px},
        {"reprojection_p90_px", model.reprojection_p90_px},
        {"observations", model.observations},
        {"track_length_median", model.track_length_median},
        {"track_length_mean", model.track_length_mean}}},
      {"th_v", o.th_v},
      {"min_detection_ratio", o.min_detection_ratio},
      {"max_view_angle_deg", o.max_view_angle_deg},
      {"back_face_culling", o.back_face_culling},
      {"duplicates", o.duplicates == DuplicateRule::kLiteral ? "literal" : "merge-same-position"},
      {"occlusion_test", o.occlusion_test},
      {"aggregation", DescriptorAggregationName(o.aggregation)},
      {"refine_points", o.refine_points},
      {"refine_min_angle_deg", o.refine_min_angle_deg},
      {"exclude_images", o.exclude_images},
      {"normals", NormalSourceName(rec.normal_source)},
      {"source", rec.source},
      {"training_images", training_images}};
}

}  // namespace

std::vector<std::string> BuildWarnings(const BuildStatistics& s, std::size_t keypoints_kept) {
  std::vector<std::string> warnings;
  // A usable map keeps a few percent of the points or more (docs/map-builder.md's table).
  constexpr double kTinyShare = 0.02;
  if (s.points_in > 0 &&
      static_cast<double>(keypoints_kept) < kTinyShare * static_cast<double>(s.points_in)) {
    warnings.push_back(fmt::format(
        "only {} of {} points ({:.2f} %) became keypoints: few of the model's points coincide "
        "with a unique keypoint of this extractor within th_d = {:.2f} px{}",
        keypoints_kept, s.points_in,
        100.0 * static_cast<double>(keypoints_kept) / static_cast<double>(s.points_in), s.th_d,
        s.model.HasReprojection()
            ? fmt::format(" (the model reprojects with a median error of {:.2f} px)",
                          s.model.reprojection_median_px)
            : ""));
  }
  if (s.model.HasReprojection() && s.model.reprojection_median_px > s.th_d) {
    warnings.push_back(fmt::format(
        "the model's median reprojection error, {:.2f} px, exceeds th_d = {:.2f} px: most of its "
        "points cannot find their keypoint; a larger th_d (or th_d_from_model, which follows the "
        "model) keeps more",
        s.model.reprojection_median_px, s.th_d));
  }
  return warnings;
}

namespace {

// The options a build runs with: th_d from the model's accuracy, and with a report the build's
// own th_d beside the paper's radii.
MapBuilderOptions EffectiveOptions(const MapBuilderOptions& given, const ModelStatistics& model) {
  MapBuilderOptions options = given;
  options.th_d = MatchRadiusFor(given, model);
  if (options.collect_report && options.report_radii.size() < 8 &&
      std::find(options.report_radii.begin(), options.report_radii.end(), options.th_d) ==
          options.report_radii.end()) {
    options.report_radii.push_back(options.th_d);
    std::sort(options.report_radii.rbegin(), options.report_radii.rend());
  }
  options.Check();
  return options;
}

struct TrainingSet {
  std::set<std::string> excluded;  // exclude_images
  std::vector<const Image*> images;
  std::set<std::uint32_t> ids;
};

// Training images: the model's, minus the excluded ones, in id order.
TrainingSet SelectTrainingImages(const Reconstruction& rec, const MapBuilderOptions& options) {
  TrainingSet training;
  training.excluded = {options.exclude_images.begin(), options.exclude_images.end()};
  for (const std::string& name : training.excluded) {
    if (rec.FindImageByName(name) == nullptr) {
      throw InputError(fmt::format("exclude_images: '{}' is not an image of the model", name));
    }
  }
  for (const auto& [id, image] : rec.images) {
    if (training.excluded.count(image.name)) continue;
    training.images.push_back(&image);
    training.ids.insert(id);
  }
  if (training.images.empty()) throw InputError("no training images left after exclude_images");
  for (const Image* image : training.images) {
    if (!rec.cameras.count(image->camera_id)) {
      throw InputError(fmt::format("image '{}' names camera {} which the model lacks", image->name,
                                   image->camera_id));
    }
  }
  return training;
}

struct CandidatePoints {
  std::vector<Eigen::Vector3d> positions;
  std::vector<Eigen::Vector3d> normals;  // empty when the model has none
};

// Points considered: with exclusions, those still observed by two remaining images (points
// with tracks) -- the others could not have been triangulated without the held-out images.
CandidatePoints SelectPoints(const Reconstruction& rec, const TrainingSet& training) {
  std::vector<std::size_t> point_index;  // into rec.points
  for (std::size_t i = 0; i < rec.points.size(); ++i) {
    const Point3D& p = rec.points[i];
    if (!training.excluded.empty() && !p.track.empty()) {
      int remaining = 0;
      for (const TrackElement& t : p.track) remaining += training.ids.count(t.image_id) > 0;
      if (remaining < 2) continue;
    }
    point_index.push_back(i);
  }
  CandidatePoints points;
  points.positions.reserve(point_index.size());
  for (std::size_t i : point_index) points.positions.push_back(rec.points[i].xyz);
  if (rec.normals.size() == rec.points.size()) {
    for (std::size_t i : point_index) points.normals.push_back(rec.normals[i]);
  }
  return points;
}

// What Fig. 1 found in each training image.
struct ViewResults {
  std::vector<std::vector<Correspondence>> correspondences;
  std::vector<std::vector<std::uint8_t>> visible;
  std::vector<std::vector<std::uint8_t>> unique_masks;  // ViewMatch::unique_within_radius
  std::vector<std::uint32_t> keypoints_per_image;
};

// Fig. 1 per training image, on all cores.
ViewResults MatchTrainingViews(const Reconstruction& rec, const TrainingSet& training,
                               const CandidatePoints& points, const FeatureSource& features_of,
                               const MapBuilderOptions& options) {
  const std::size_t m = training.images.size();
  ViewResults views;
  views.correspondences.resize(m);
  views.visible.resize(m);
  views.unique_masks.resize(m);
  views.keypoints_per_image.resize(m);
  ParallelFor(m,
              [&](std::size_t j) {
                const Image& image = *training.images[j];
                const Camera& camera = rec.cameras.at(image.camera_id);
                Features features;
                features_of(image, camera, &features);
                views.keypoints_per_image[j] = static_cast<std::uint32_t>(features.size());
                ViewMatch match =
                    MatchPointsToView(points.positions, points.normals, camera,
                                      image.cam_from_world, features.keypoints, options);
                views.correspondences[j] =
                    ViewCorrespondences(features, match, static_cast<std::uint32_t>(j), options);
                views.visible[j] = std::move(match.visible);
                views.unique_masks[j] = std::move(match.unique_within_radius);
              },
              {.num_threads = options.num_threads,
               .label = "building map",
               .show_progress = options.show_progress});
  return views;
}

// n_i1, n_i2 and the correspondences of each point.
struct PointCounts {
  std::vector<std::uint16_t> n_i1, n_i2;
  std::vector<std::vector<const Correspondence*>> views_of;
  // When images were left out, points no remaining image sees are not "considered".
  std::vector<std::uint8_t> considered;
};

PointCounts CountViews(const ViewResults& views, std::size_t n, bool images_excluded) {
  PointCounts counts;
  counts.n_i1.assign(n, 0);
  counts.n_i2.assign(n, 0);
  counts.views_of.resize(n);
  for (std::size_t j = 0; j < views.visible.size(); ++j) {
    for (std::size_t i = 0; i < n; ++i)
      counts.n_i1[i] = static_cast<std::uint16_t>(counts.n_i1[i] + views.visible[j][i]);
    for (const Correspondence& c : views.correspondences[j]) counts.views_of[c.point].push_back(&c);
  }
  for (std::size_t i = 0; i < n; ++i) {
    counts.n_i2[i] = static_cast<std::uint16_t>(counts.views_of[i].size());
  }
  counts.considered.assign(n, 1);
  if (images_excluded) {
    for (std::size_t i = 0; i < n; ++i) counts.considered[i] = counts.n_i1[i] > 0;
  }
  return counts;
}

// The map: its header, then every considered point that passes th_v and min_detection_ratio,
// with its aggregated descriptor and observations; then the forest.
void AssembleMap(const Reconstruction& rec, const TrainingSet& training,
                 const CandidatePoints& points, const PointCounts& counts,
                 const MapBuilderOptions& options, KeypointMap* map) {
  for (const Image* image : training.images) {
    map->images.push_back({image->name, rec.cameras.at(image->camera_id), image->cam_from_world});
  }
  map->descriptor_offsets.push_back(0);
  map->observation_offsets.push_back(0);
  for (std::size_t i = 0; i < points.positions.size(); ++i) {
    if (!counts.considered[i]) continue;
    ++map->points_in;
    const std::uint16_t n_i1 = counts.n_i1[i], n_i2 = counts.n_i2[i];
    const bool kept = n_i2 > options.th_v && n_i2 >= options.min_detection_ratio * n_i1 && n_i2 > 0;
    if (!kept) continue;
    std::vector<std::uint8_t> rows;
    std::vector<KeypointObservation> observations;
    ChooseConsistentCandidates(counts.views_of[i], &rows, &observations);
    const std::vector<std::uint8_t> descriptor = AggregateDescriptors(rows, options.aggregation);
    map->positions.push_back(
        options.refine_points
            ? RefineToObservations(points.positions[i], observations, map->images,
                                   {.min_triangulation_angle_deg = options.refine_min_angle_deg,
                                    .max_error_px = options.th_d})
            : points.positions[i]);
    map->normals.push_back(points.normals.empty() ? Eigen::Vector3f::Zero().eval()
                                                  : points.normals[i].cast<float>().eval());
    map->num_visible.push_back(n_i1);
    map->num_detected.push_back(n_i2);
    map->descriptors.insert(map->descriptors.end(), descriptor.begin(), descriptor.end());
    map->descriptor_offsets.push_back(static_cast<std::uint32_t>(map->num_descriptors()));
    map->observations.insert(map->observations.end(), observations.begin(), observations.end());
    map->observation_offsets.push_back(static_cast<std::uint32_t>(map->observations.size()));
  }
  map->observation_rms_px = ObservationRmsError(*map);
  if (options.build_forest && map->num_descriptors() >= 2) {
    map->forest =
        BuildDescriptorForest(map->descriptors.data(), map->num_descriptors(), options.forest);
  }
}

// Fig. 6's counts: per report radius, each point's n_i2 under that radius, and per image the
// points detected there split by that n_i2.
void CollectReport(const ViewResults& views, const PointCounts& counts,
                   const MapBuilderOptions& options, BuildStatistics* s) {
  constexpr int kFigure6Threshold = 6;  // Fig. 6 splits at th_v = 6
  const std::size_t m = views.unique_masks.size(), n = counts.considered.size();
  const std::size_t radii = options.report_radii.size();
  s->report_radii = options.report_radii;
  s->num_detected_by_radius.assign(radii, {});
  s->detected_low_per_image.assign(radii, std::vector<std::uint32_t>(m, 0));
  s->detected_high_per_image.assign(radii, std::vector<std::uint32_t>(m, 0));
  for (std::size_t r = 0; r < radii; ++r) {
    std::vector<std::uint16_t> count(n, 0);
    for (std::size_t j = 0; j < m; ++j) {
      for (std::size_t i = 0; i < n; ++i)
        count[i] = static_cast<std::uint16_t>(count[i] + ((views.unique_masks[j][i] >> r) & 1u));
    }
    for (std::size_t j = 0; j < m; ++j) {
      for (std::size_t i = 0; i < n; ++i) {
        if (!counts.considered[i] || !((views.unique_masks[j][i] >> r) & 1u)) continue;
        (count[i] > kFigure6Threshold ? s->detected_high_per_image
                                      : s->detected_low_per_image)[r][j]++;
      }
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (counts.considered[i]) s->num_detected_by_radius[r].push_back(count[i]);
    }
  }
}

BuildStatistics CollectStatistics(const ModelStatistics& model, const TrainingSet& training,
                                  const ViewResults& views, const PointCounts& counts,
                                  const MapBuilderOptions& options, std::uint64_t points_in) {
  const std::size_t m = training.images.size(), n = counts.considered.size();
  BuildStatistics s;
  s.model = model;
  s.th_d = options.th_d;
  s.points_in = points_in;
  s.training_images = m;
  for (const Image* image : training.images) s.image_names.push_back(image->name);
  s.keypoints_per_image = views.keypoints_per_image;
  s.projected_per_image.assign(m, 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (counts.considered[i]) s.num_visible.push_back(counts.n_i1[i]);
  }
  for (std::size_t j = 0; j < m; ++j) {
    for (std::size_t i = 0; i < n; ++i) s.projected_per_image[j] += views.visible[j][i];
  }
  if (options.collect_report) CollectReport(views, counts, options, &s);
  return s;
}

}  // namespace

MapBuildResult BuildKeypointMap(const Reconstruction& rec, const FeatureSource& features_of,
                                const ExtractorInfo& extractor, const MapBuilderOptions& given) {
  given.Check();
  const auto start = std::chrono::steady_clock::now();
  const ModelStatistics model = MeasureModel(rec);
  const MapBuilderOptions options = EffectiveOptions(given, model);
  const TrainingSet training = SelectTrainingImages(rec, options);
  const CandidatePoints points = SelectPoints(rec, training);
  const ViewResults views = MatchTrainingViews(rec, training, points, features_of, options);
  const PointCounts counts = CountViews(views, points.positions.size(), !training.excluded.empty());

  MapBuildResult result;
  result.map.extractor = extractor;
  result.map.settings_json =
      OptionsJson(options, given.th_d, rec, training.images.size(), model).dump();
  AssembleMap(rec, training, points, counts, options, &result.map);
  result.statistics =
      CollectStatistics(model, training, views, counts, options, result.map.points_in);
  BuildStatistics& s = result.statistics;
  s.seconds_total = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  s.seconds_per_image = s.seconds_total / static_cast<double>(training.images.size());
  return result;
}

MapBuildResult BuildKeypointMap(const Reconstruction& rec, const std::filesystem::path& image_dir,
                                const MapBuilderOptions& options,
                                const ExtractorOptions& extractor_options) {
  extractor_options.Check();
  // Every image must exist before hours of work start.
  const std::set<std::string> excluded(options.exclude_images.begin(),
                                       options.exclude_images.end());
  for (const auto& [id, image] : rec.images) {
    std::error_code error;
    if (!excluded.count(image.name) &&
        !std::filesystem::is_regular_file(image_dir / image.name, error)) {
      ThrowInputError(image_dir / image.name,
                      fmt::format("training image '{}' of the model is missing", image.name));
    }
  }
  std::mutex seconds_mutex;
  double extraction_seconds = 0;
  const FeatureSource extract = [&](const Image& image, const Camera& camera, Features* out) {
    const cv::Mat gray = ReadGrayImage(image_dir / image.name);
    if (gray.cols != camera.width || gray.rows != camera.height) {
      ThrowInputError(image_dir / image.name,
                      fmt::format("image is {}x{} but its camera is {}x{}", gray.cols, gray.rows,
                                  camera.width, camera.height));
    }
    const auto t0 = std::chrono::steady_clock::now();
    CreateFeatureExtractor(extractor_options)->Extract(gray, out);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::lock_guard lock(seconds_mutex);
    extraction_seconds += seconds;
  };
  // The work is parallel over images; OpenCV's own threads on top would oversubscribe the cores.
  const int previous_cv_threads = cv::getNumThreads();
  cv::setNumThreads(1);
  MapBuildResult result;
  try {
    result =
        BuildKeypointMap(rec, extract, CreateFeatureExtractor(extractor_options)->Info(), options);
  } catch (...) {
    cv::setNumThreads(previous_cv_threads);
    throw;
  }
  cv::setNumThreads(previous_cv_threads);
  result.statistics.cpu_seconds_extraction = extraction_seconds;
  return result;
}

}  // namespace sextant
