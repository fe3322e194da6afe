// Fig. 1 on one training image: which points it sees, which of them land on exactly one
// detection, and the keypoints (with their orientation duplicates) that each such point takes.
#include "view_matching.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>

#include "sextant/core/pixel_convention.h"
#include "sextant/features/keypoint_grid.h"

namespace sextant {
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

// Distance along the view: z for a perspective camera, the range for a fisheye one (whose
// rays reach behind the image plane).
double ViewDepth(const Camera& camera, const Eigen::Vector3d& x) {
  return camera.IsFisheye() ? x.norm() : x.z();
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
    const CameraDomain domain = camera.Domain();
    for (const Eigen::Vector3d& p : points) {
      const Eigen::Vector3d x = cam_from_world * p;
      Eigen::Vector2d uv;
      if (!camera.Project(x, domain, &uv)) continue;
      if (!InsideImage(uv.x(), uv.y(), camera.width, camera.height)) continue;
      float& d = depth_[Index(uv)];
      d = std::min(d, static_cast<float>(ViewDepth(camera, x)));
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

  const CameraDomain domain = camera.Domain();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d x = cam_from_world * points[i];
    Eigen::Vector2d uv;
    if (!camera.Project(x, domain, &uv)) continue;
    if (!InsideImage(uv.x(), uv.y(), camera.width, camera.height)) continue;
    if (cull) {
      // Eq. (1), read as: the view is culled when n . (C - X) / |C - X| < cos(60 deg), i.e.
      // the angle between the normal and the ray from the point to this camera exceeds 60 deg.
      const Eigen::Vector3d to_camera = (centre - points[i]).normalized();
      if (normals[i].dot(to_camera) < cos_max_angle) continue;
    }
    if (occlusion && ViewDepth(camera, x) >
                         (1.0 + options.occlusion_depth_tolerance) * occlusion->NearestDepth(uv)) {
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

}  // namespace

std::vector<Correspondence> ViewCorrespondences(const Features& features, const ViewMatch& match,
                                                std::uint32_t image,
                                                const MapBuilderOptions& options) {
  const std::vector<std::int32_t> by_x = SortByX(features);
  std::vector<Correspondence> correspondences;
  for (std::size_t i = 0; i < match.keypoint.size(); ++i) {
    if (match.keypoint[i] < 0) continue;
    Correspondence c;
    c.point = static_cast<std::uint32_t>(i);
    c.image = image;
    CollectCandidates(features, by_x, match.keypoint[i], options.same_position_px,
                      options.duplicates == DuplicateRule::kMergeSamePosition, &c);
    correspondences.push_back(std::move(c));
  }
  return correspondences;
}

}  // namespace sextant
