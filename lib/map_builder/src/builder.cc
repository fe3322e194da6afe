#include "sextant/map_builder/builder.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>
#include <nlohmann/json.hpp>
#include <numeric>
#include <opencv2/core/utility.hpp>
#include <set>
#include <unordered_map>

#include "sextant/core/error.h"
#include "sextant/core/parallel.h"
#include "sextant/core/pixel_convention.h"
#include "sextant/features/keypoint_grid.h"
#include "sextant/image/gray_decoder.h"
#include "view_matching.h"

namespace sextant {

void MapBuilderOptions::Check() const {
  auto fail = [](const std::string& what) { throw InputError("map builder option " + what); };
  if (!(th_d > 0 && th_d < 1000)) fail(fmt::format("th_d must be in (0, 1000) px, got {}", th_d));
  forest.Check();
  if (!(th_d_error_factor > 0 && th_d_error_factor < 100)) {
    fail(fmt::format("th_d_error_factor must be in (0, 100), got {}", th_d_error_factor));
  }
  if (!(th_d_max >= th_d && th_d_max < 1000)) {
    fail(fmt::format("th_d_max must be in [th_d, 1000) px, got {}", th_d_max));
  }
  if (th_v < 0 || th_v > 65534) fail(fmt::format("th_v must be in [0, 65534], got {}", th_v));
  if (!(min_detection_ratio >= 0 && min_detection_ratio <= 1)) {
    fail(fmt::format("min_detection_ratio must be in [0, 1], got {}", min_detection_ratio));
  }
  if (!(max_view_angle_deg > 0 && max_view_angle_deg <= 180)) {
    fail(fmt::format("max_view_angle must be in (0, 180] degrees, got {}", max_view_angle_deg));
  }
  if (!(same_position_px >= 0 && same_position_px < th_d)) {
    fail("same_position_px must be in [0, th_d)");
  }
  if (!(occlusion_cell_px >= 1 && occlusion_cell_px <= 256)) {
    fail("occlusion_cell_px must be in [1, 256]");
  }
  if (!(occlusion_depth_tolerance >= 0 && occlusion_depth_tolerance < 1)) {
    fail("occlusion_depth_tolerance must be in [0, 1)");
  }
  if (report_radii.size() > 8) fail("report_radii holds at most 8 radii");
  for (double r : report_radii) {
    if (!(r > 0 && r < 1000)) fail("report_radii must be in (0, 1000) px");
  }
  if (num_threads < 0) fail("num_threads must be >= 0");
}

MapBuilderOptions MapBuilderOptions::Paper() {
  MapBuilderOptions o;
  o.th_d = 5;
  o.th_d_from_model = false;
  o.th_v = 7;
  o.min_detection_ratio = 0;
  o.duplicates = DuplicateRule::kLiteral;
  o.aggregation = DescriptorAggregation::kMean;
  return o;
}

namespace {

// The positions matched against: every keypoint, or with kMergeSamePosition one per position
// shared by several keypoints (SIFT's orientation duplicates), the first of them in (x, y) order.
struct Detections {
  std::vector<Keypoint> positions;
  std::vector<std::int32_t> keypoint;  // the keypoint index of each position
};

Detections CollectDetections(const std::vector<Keypoint>& keypoints,
                             const MapBuilderOptions& options) {
  // Sort keypoint indices by position so that duplicates are adjacent.
  std::vector<std::int32_t> order(keypoints.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::int32_t a, std::int32_t b) {
    const Keypoint &ka = keypoints[static_cast<std::size_t>(a)],
                   &kb = keypoints[static_cast<std::size_t>(b)];
    return ka.x != kb.x ? ka.x < kb.x : ka.y < kb.y;
  });
  const bool merge = options.duplicates == DuplicateRule::kMergeSamePosition;
  const double same2 = options.same_position_px * options.same_position_px;
  Detections detections;
  for (std::int32_t index : order) {
    const Keypoint& k = keypoints[static_cast<std::size_t>(index)];
    if (merge && !detections.positions.empty()) {
      // A duplicate sits at the same x (sorted), so it is among the last few detections.
      bool merged = false;
      for (std::size_t back = detections.positions.size(); back-- > 0;) {
        const Keypoint& d = detections.positions[back];
        if (k.x - d.x > options.same_position_px) break;
        const double dx = k.x - d.x, dy = k.y - d.y;
        if (dx * dx + dy * dy <= same2) {
          merged = true;
          break;
        }
      }
      if (merged) continue;
    }
    detections.positions.push_back(k);
    detections.keypoint.push_back(index);
  }
  return detections;
}

// Depth buffer of the whole cloud on a coarse grid, for the optional occlusion test.
class OcclusionBuffer {
 public:
  OcclusionBuffer(const std::vector<Eigen::Vector3d>& points, const Camera& camera,
                  const Rigid3& cam_from_world, double cell)
      : cell_(cell),
        columns_(static_cast<int>(std::ceil(camera.width / cell)) + 1),
        rows_(static_cast<int>(std::ceil(camera.height / cell)) + 1),
        depth_(static_cast<std::size_t>(columns_ * rows_), std::numeric_limits<float>::infinity()) {
    for (const Eigen::Vector3d& p : points) {
      const Eigen::Vector3d x = cam_from_world * p;
      if (x.z() <= 0) continue;
      const Eigen::Vector2d uv = camera.ImageFromCam(x);
      if (!InsideImage(uv.x(), uv.y(), camera.width, camera.height)) continue;
      float& d = depth_[Index(uv)];
      d = std::min(d, static_cast<float>(x.z()));
    }
  }
  float NearestDepth(const Eigen::Vector2d& uv) const { return depth_[Index(uv)]; }

 private:
  std::size_t Index(const Eigen::Vector2d& uv) const {
    const int gx = std::clamp(static_cast<int>((uv.x() + 0.5) / cell_), 0, columns_ - 1);
    const int gy = std::clamp(static_cast<int>((uv.y() + 0.5) / cell_), 0, rows_ - 1);
    return static_cast<std::size_t>(gy * columns_ + gx);
  }
  double cell_;
  int columns_, rows_;
  std::vector<float> depth_;
};

double MaxRadius(const MapBuilderOptions& options) {
  double r = options.th_d;
  if (options.collect_report) {
    for (double radius : options.report_radii) r = std::max(r, radius);
  }
  return r;
}

}  // namespace

ViewMatch MatchPointsToView(const std::vector<Eigen::Vector3d>& points,
                            const std::vector<Eigen::Vector3d>& normals, const Camera& camera,
                            const Rigid3& cam_from_world, const std::vector<Keypoint>& keypoints,
                            const MapBuilderOptions& options) {
  const std::size_t n = points.size();
  ViewMatch result;
  result.visible.assign(n, 0);
  result.keypoint.assign(n, -1);
  if (options.collect_report) result.unique_within_radius.assign(n, 0);

  const Detections detections = CollectDetections(keypoints, options);
  const double max_radius = MaxRadius(options);
  const KeypointGrid grid(detections.positions, camera.width, camera.height,
                          std::max(max_radius, 1.0));
  const bool cull = options.back_face_culling && normals.size() == n;
  const double cos_max_angle = std::cos(options.max_view_angle_deg * M_PI / 180.0);
  const Eigen::Vector3d centre = cam_from_world.Centre();
  std::optional<OcclusionBuffer> occlusion;
  if (options.occlusion_test) {
    occlusion.emplace(points, camera, cam_from_world, options.occlusion_cell_px);
  }
  const std::size_t num_radii = options.collect_report ? options.report_radii.size() : 0;

  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d x = cam_from_world * points[i];
    if (!(x.z() > 0)) continue;
    const Eigen::Vector2d uv = camera.ImageFromCam(x);
    if (!InsideImage(uv.x(), uv.y(), camera.width, camera.height)) continue;
    if (cull) {
      // Eq. (1), read as: the view is culled when n . (C - X) / |C - X| < cos(60 deg), i.e.
      // the angle between the normal and the ray from the point to this camera exceeds 60 deg.
      const Eigen::Vector3d to_camera = (centre - points[i]).normalized();
      if (normals[i].dot(to_camera) < cos_max_angle) continue;
    }
    if (occlusion &&
        x.z() > (1.0 + options.occlusion_depth_tolerance) * occlusion->NearestDepth(uv)) {
      continue;
    }
    result.visible[i] = 1;

    int count = 0;
    std::int32_t found = -1;
    std::array<int, 8> count_within{};
    std::array<double, 8> radius2{};
    for (std::size_t r = 0; r < num_radii; ++r) {
      radius2[r] = options.report_radii[r] * options.report_radii[r];
    }
    const double th_d2 = options.th_d * options.th_d;
    grid.ForEachWithin(uv.x(), uv.y(), max_radius, [&](std::uint32_t detection, double d2) {
      if (d2 < th_d2) {
        ++count;
        found = detections.keypoint[detection];
      }
      for (std::size_t r = 0; r < num_radii; ++r) count_within[r] += d2 < radius2[r];
    });
    if (count == 1) result.keypoint[i] = found;
    for (std::size_t r = 0; r < num_radii; ++r) {
      if (count_within[r] == 1)
        result.unique_within_radius[i] |= static_cast<std::uint8_t>(1u << r);
    }
  }
  return result;
}

namespace {

double SquaredDistance(const std::uint8_t* a, const std::uint8_t* b) {
  int sum = 0;
  for (int d = 0; d < kDescriptorSize; ++d) {
    const int diff = a[d] - b[d];
    sum += diff * diff;
  }
  return sum;
}

double SquaredDistance(const std::uint8_t* a, const std::array<double, kDescriptorSize>& b) {
  double sum = 0;
  for (int d = 0; d < kDescriptorSize; ++d) {
    const double diff = a[d] - b[static_cast<std::size_t>(d)];
    sum += diff * diff;
  }
  return sum;
}

}  // namespace

std::vector<std::uint8_t> AggregateDescriptors(const std::vector<std::uint8_t>& rows,
                                               DescriptorAggregation aggregation) {
  const std::size_t n = rows.size() / kDescriptorSize;
  if (n == 0 || aggregation == DescriptorAggregation::kAll) return rows;
  if (aggregation == DescriptorAggregation::kMedoid) {
    std::size_t best = 0;
    double best_sum = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < n; ++i) {
      double sum = 0;
      for (std::size_t j = 0; j < n; ++j) {
        sum += std::sqrt(SquaredDistance(&rows[i * kDescriptorSize], &rows[j * kDescriptorSize]));
      }
      if (sum < best_sum) best_sum = sum, best = i;
    }
    return {rows.begin() + static_cast<std::ptrdiff_t>(best * kDescriptorSize),
            rows.begin() + static_cast<std::ptrdiff_t>((best + 1) * kDescriptorSize)};
  }
  std::array<double, kDescriptorSize> mean{};
  for (std::size_t i = 0; i < n; ++i) {
    for (int d = 0; d < kDescriptorSize; ++d)
      mean[static_cast<std::size_t>(d)] += rows[i * kDescriptorSize + static_cast<std::size_t>(d)];
  }
  double scale = 1.0 / static_cast<double>(n);
  if (aggregation == DescriptorAggregation::kRenormalizedMean) {
    // Averaging shrinks the norm (the 2D descriptors point in different directions); restore
    // the byte scale of a SIFT descriptor, whose L2 norm is 512.
    double norm = 0;
    for (double v : mean) norm += v * v;
    norm = std::sqrt(norm);
    scale = norm > 0 ? 512.0 / norm : 0.0;
  }
  std::vector<std::uint8_t> out(kDescriptorSize);
  for (int d = 0; d < kDescriptorSize; ++d) {
    const double v = std::round(mean[static_cast<std::size_t>(d)] * scale);
    out[static_cast<std::size_t>(d)] = static_cast<std::uint8_t>(std::clamp(v, 0.0, 255.0));
  }
  return out;
}

namespace {

// One view's correspondence: the 2D keypoint (first of its position) and all keypoints at that
// position (the orientation duplicates), whose descriptors are candidates.
struct Correspondence {
  std::uint32_t point = 0;
  std::uint32_t image = 0;
  KeypointObservation observation;
  std::vector<std::uint8_t> candidates;            // rows of 128 bytes
  std::vector<KeypointObservation> candidate_obs;  // one per row
};

// Keypoint indices sorted by x, to find the keypoints at one position quickly.
std::vector<std::int32_t> SortByX(const Features& features) {
  std::vector<std::int32_t> order(features.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::int32_t a, std::int32_t b) {
    return features.keypoints[static_cast<std::size_t>(a)].x <
           features.keypoints[static_cast<std::size_t>(b)].x;
  });
  return order;
}

// All keypoints at the position of keypoint `first` (its orientation duplicates when merging).
void CollectCandidates(const Features& features, const std::vector<std::int32_t>& by_x,
                       std::int32_t first, double same_position_px, bool merge, Correspondence* c) {
  auto add = [&](std::size_t k) {
    const Keypoint& kp = features.keypoints[k];
    const auto d = features.Descriptor(k);
    c->candidates.insert(c->candidates.end(), d.begin(), d.end());
    c->candidate_obs.push_back({c->image, kp.x, kp.y, kp.scale, kp.orientation});
  };
  const Keypoint& k0 = features.keypoints[static_cast<std::size_t>(first)];
  add(static_cast<std::size_t>(first));
  if (!merge) return;
  auto it = std::lower_bound(by_x.begin(), by_x.end(), k0.x - same_position_px,
                             [&](std::int32_t k, double x) {
                               return features.keypoints[static_cast<std::size_t>(k)].x < x;
                             });
  for (; it != by_x.end(); ++it) {
    const Keypoint& kp = features.keypoints[static_cast<std::size_t>(*it)];
    if (kp.x > k0.x + same_position_px) break;
    if (*it == first) continue;
    const double dx = kp.x - k0.x, dy = kp.y - k0.y;
    if (dx * dx + dy * dy <= same_position_px * same_position_px) {
      add(static_cast<std::size_t>(*it));
    }
  }
}

// Picks one candidate per view so that the chosen descriptors agree: views with a single
// candidate fix the reference (their mean); every other view takes its candidate nearest to it.
// Without this, averaging would mix descriptors computed at different orientations.
void ChooseConsistentCandidates(std::vector<const Correspondence*>& views,
                                std::vector<std::uint8_t>* rows,
                                std::vector<KeypointObservation>* observations) {
  std::array<double, kDescriptorSize> reference{};
  int single = 0;
  for (const Correspondence* c : views) {
    if (c->candidate_obs.size() != 1) continue;
    for (int d = 0; d < kDescriptorSize; ++d)
      reference[static_cast<std::size_t>(d)] += c->candidates[static_cast<std::size_t>(d)];
    ++single;
  }
  if (single > 0) {
    for (double& v : reference) v /= single;
  } else {
    for (int d = 0; d < kDescriptorSize; ++d)
      reference[static_cast<std::size_t>(d)] = views[0]->candidates[static_cast<std::size_t>(d)];
  }
  for (const Correspondence* c : views) {
    std::size_t best = 0;
    double best_d2 = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < c->candidate_obs.size(); ++k) {
      const double d2 = SquaredDistance(&c->candidates[k * kDescriptorSize], reference);
      if (d2 < best_d2) best_d2 = d2, best = k;
    }
    rows->insert(rows->end(),
                 c->candidates.begin() + static_cast<std::ptrdiff_t>(best * kDescriptorSize),
                 c->candidates.begin() + static_cast<std::ptrdiff_t>((best + 1) * kDescriptorSize));
    observations->push_back(c->candidate_obs[best]);
  }
}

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
      {"exclude_images", o.exclude_images},
      {"normals", NormalSourceName(rec.normal_source)},
      {"source", rec.source},
      {"training_images", training_images}};
}

}  // namespace

double MatchRadiusFor(const MapBuilderOptions& options, const ModelStatistics& model) {
  if (!options.th_d_from_model || !model.HasReprojection()) return options.th_d;
  const double from_model = options.th_d_error_factor * model.reprojection_median_px;
  return std::max(options.th_d, std::min(from_model, options.th_d_max));
}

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

MapBuildResult BuildKeypointMap(const Reconstruction& rec, const FeatureSource& features_of,
                                const ExtractorInfo& extractor, const MapBuilderOptions& given) {
  given.Check();
  const auto start = std::chrono::steady_clock::now();
  const ModelStatistics model = MeasureModel(rec);
  MapBuilderOptions options = given;
  options.th_d = MatchRadiusFor(given, model);
  if (options.collect_report && options.report_radii.size() < 8 &&
      std::find(options.report_radii.begin(), options.report_radii.end(), options.th_d) ==
          options.report_radii.end()) {
    // The report shows the build's own th_d beside the paper's radii.
    options.report_radii.push_back(options.th_d);
    std::sort(options.report_radii.rbegin(), options.report_radii.rend());
  }
  options.Check();

  // Training images: the model's, minus the excluded ones, in id order.
  const std::set<std::string> excluded(options.exclude_images.begin(),
                                       options.exclude_images.end());
  for (const std::string& name : excluded) {
    if (rec.FindImageByName(name) == nullptr) {
      throw InputError(fmt::format("exclude_images: '{}' is not an image of the model", name));
    }
  }
  std::vector<const Image*> training;
  std::set<std::uint32_t> training_ids;
  for (const auto& [id, image] : rec.images) {
    if (excluded.count(image.name)) continue;
    training.push_back(&image);
    training_ids.insert(id);
  }
  if (training.empty()) throw InputError("no training images left after exclude_images");
  for (const Image* image : training) {
    if (!rec.cameras.count(image->camera_id)) {
      throw InputError(fmt::format("image '{}' names camera {} which the model lacks", image->name,
                                   image->camera_id));
    }
  }

  // Points considered: with exclusions, those still observed by two remaining images (points
  // with tracks) -- the others could not have been triangulated without the held-out images.
  std::vector<std::size_t> point_index;  // into rec.points
  for (std::size_t i = 0; i < rec.points.size(); ++i) {
    const Point3D& p = rec.points[i];
    if (!excluded.empty() && !p.track.empty()) {
      int remaining = 0;
      for (const TrackElement& t : p.track) remaining += training_ids.count(t.image_id) > 0;
      if (remaining < 2) continue;
    }
    point_index.push_back(i);
  }
  std::vector<Eigen::Vector3d> positions, normals;
  positions.reserve(point_index.size());
  for (std::size_t i : point_index) positions.push_back(rec.points[i].xyz);
  if (rec.normals.size() == rec.points.size()) {
    for (std::size_t i : point_index) normals.push_back(rec.normals[i]);
  }

  // Fig. 1 per training image, on all cores.
  const std::size_t m = training.size(), n = positions.size();
  std::vector<std::vector<Correspondence>> correspondences(m);
  std::vector<std::vector<std::uint8_t>> visible(m);
  std::vector<std::vector<std::uint8_t>> unique_masks(m);
  std::vector<std::uint32_t> keypoints_per_image(m);
  ParallelFor(m,
              [&](std::size_t j) {
                const Image& image = *training[j];
                const Camera& camera = rec.cameras.at(image.camera_id);
                Features features;
                features_of(image, camera, &features);
                keypoints_per_image[j] = static_cast<std::uint32_t>(features.size());
                ViewMatch match = MatchPointsToView(
                    positions, normals, camera, image.cam_from_world, features.keypoints, options);
                const std::vector<std::int32_t> by_x = SortByX(features);
                for (std::size_t i = 0; i < n; ++i) {
                  if (match.keypoint[i] < 0) continue;
                  Correspondence c;
                  c.point = static_cast<std::uint32_t>(i);
                  c.image = static_cast<std::uint32_t>(j);
                  CollectCandidates(features, by_x, match.keypoint[i], options.same_position_px,
                                    options.duplicates == DuplicateRule::kMergeSamePosition, &c);
                  correspondences[j].push_back(std::move(c));
                }
                visible[j] = std::move(match.visible);
                unique_masks[j] = std::move(match.unique_within_radius);
              },
              {.num_threads = options.num_threads,
               .label = "building map",
               .show_progress = options.show_progress});

  // n_i1, n_i2 and the correspondences of each point.
  std::vector<std::uint16_t> n_i1(n, 0), n_i2(n, 0);
  std::vector<std::vector<const Correspondence*>> views_of(n);
  for (std::size_t j = 0; j < m; ++j) {
    for (std::size_t i = 0; i < n; ++i)
      n_i1[i] = static_cast<std::uint16_t>(n_i1[i] + visible[j][i]);
    for (const Correspondence& c : correspondences[j]) views_of[c.point].push_back(&c);
  }
  for (std::size_t i = 0; i < n; ++i) n_i2[i] = static_cast<std::uint16_t>(views_of[i].size());

  // When images were left out, points no remaining image sees are not "considered".
  std::vector<std::uint8_t> considered(n, 1);
  if (!excluded.empty()) {
    for (std::size_t i = 0; i < n; ++i) considered[i] = n_i1[i] > 0;
  }

  MapBuildResult result;
  KeypointMap& map = result.map;
  map.extractor = extractor;
  map.settings_json = OptionsJson(options, given.th_d, rec, m, model).dump();
  for (const Image* image : training) {
    map.images.push_back({image->name, rec.cameras.at(image->camera_id), image->cam_from_world});
  }
  map.descriptor_offsets.push_back(0);
  map.observation_offsets.push_back(0);
  for (std::size_t i = 0; i < n; ++i) {
    if (!considered[i]) continue;
    ++map.points_in;
    const bool kept =
        n_i2[i] > options.th_v && n_i2[i] >= options.min_detection_ratio * n_i1[i] && n_i2[i] > 0;
    if (!kept) continue;
    std::vector<std::uint8_t> rows;
    std::vector<KeypointObservation> observations;
    ChooseConsistentCandidates(views_of[i], &rows, &observations);
    const std::vector<std::uint8_t> descriptor = AggregateDescriptors(rows, options.aggregation);
    map.positions.push_back(positions[i]);
    map.normals.push_back(normals.empty() ? Eigen::Vector3f::Zero().eval()
                                          : normals[i].cast<float>().eval());
    map.num_visible.push_back(n_i1[i]);
    map.num_detected.push_back(n_i2[i]);
    map.descriptors.insert(map.descriptors.end(), descriptor.begin(), descriptor.end());
    map.descriptor_offsets.push_back(static_cast<std::uint32_t>(map.num_descriptors()));
    map.observations.insert(map.observations.end(), observations.begin(), observations.end());
    map.observation_offsets.push_back(static_cast<std::uint32_t>(map.observations.size()));
  }

  map.observation_rms_px = ObservationRmsError(map);
  if (options.build_forest && map.num_descriptors() >= 2) {
    map.forest =
        BuildDescriptorForest(map.descriptors.data(), map.num_descriptors(), options.forest);
  }

  BuildStatistics& s = result.statistics;
  s.model = model;
  s.th_d = options.th_d;
  s.points_in = map.points_in;
  s.training_images = m;
  for (const Image* image : training) s.image_names.push_back(image->name);
  s.keypoints_per_image = keypoints_per_image;
  s.projected_per_image.assign(m, 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (considered[i]) s.num_visible.push_back(n_i1[i]);
  }
  for (std::size_t j = 0; j < m; ++j) {
    for (std::size_t i = 0; i < n; ++i) s.projected_per_image[j] += visible[j][i];
  }
  if (options.collect_report) {
    constexpr int kFigure6Threshold = 6;  // Fig. 6 splits at th_v = 6
    const std::size_t radii = options.report_radii.size();
    s.report_radii = options.report_radii;
    s.num_detected_by_radius.assign(radii, {});
    s.detected_low_per_image.assign(radii, std::vector<std::uint32_t>(m, 0));
    s.detected_high_per_image.assign(radii, std::vector<std::uint32_t>(m, 0));
    for (std::size_t r = 0; r < radii; ++r) {
      std::vector<std::uint16_t> count(n, 0);
      for (std::size_t j = 0; j < m; ++j) {
        for (std::size_t i = 0; i < n; ++i)
          count[i] = static_cast<std::uint16_t>(count[i] + ((unique_masks[j][i] >> r) & 1u));
      }
      for (std::size_t j = 0; j < m; ++j) {
        for (std::size_t i = 0; i < n; ++i) {
          if (!considered[i] || !((unique_masks[j][i] >> r) & 1u)) continue;
          (count[i] > kFigure6Threshold ? s.detected_high_per_image
                                        : s.detected_low_per_image)[r][j]++;
        }
      }
      for (std::size_t i = 0; i < n; ++i) {
        if (considered[i]) s.num_detected_by_radius[r].push_back(count[i]);
      }
    }
  }
  s.seconds_total = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  s.seconds_per_image = s.seconds_total / static_cast<double>(m);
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
