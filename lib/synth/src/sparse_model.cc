// The synthetic SfM model: SIFT on the training views, keypoints back-projected through the
// exact geometry and merged into points, tracks from the views that see each point.
#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>

#include "colour.h"
#include "sextant/core/error.h"
#include "sextant/core/parallel.h"
#include "sextant/features/keypoint_grid.h"
#include "sextant/synth/dataset.h"

namespace sextant::synth {

void SparseModelOptions::Check() const {
  extractor.Check();
  if (!(merge_distance > 0 && merge_distance < 0.1)) {
    throw InputError("merge_distance must be in (0, 0.1) metres");
  }
  if (!(max_reprojection_px > 0 && max_reprojection_px <= 10)) {
    throw InputError("max_reprojection_px must be in (0, 10]");
  }
  if (min_views < 2) throw InputError("min_views must be >= 2");
  if (num_threads < 0) throw InputError("num_threads must be >= 0");
}

namespace {

std::uint64_t CellKey(const Eigen::Vector3d& p, double cell, int dx = 0, int dy = 0, int dz = 0) {
  auto c = [&](double v, int d) {
    return static_cast<std::uint64_t>(static_cast<std::int64_t>(std::floor(v / cell)) + d) &
           0x1fffffULL;
  };
  return (c(p.x(), dx) << 42) | (c(p.y(), dy) << 21) | c(p.z(), dz);
}

}  // namespace

Reconstruction MakeSparseModel(const Scene& scene, const Camera& camera,
                               const std::vector<std::string>& names,
                               const std::vector<Rigid3>& poses,
                               const std::vector<cv::Mat>& gray_images,
                               const SparseModelOptions& options) {
  options.Check();
  if (names.size() != poses.size() || poses.size() != gray_images.size()) {
    throw InputError("MakeSparseModel: names, poses and images differ in number");
  }
  const std::size_t num_images = poses.size();
  ParallelOptions parallel;
  parallel.num_threads = options.num_threads;
  parallel.show_progress = options.show_progress;

  // SIFT on every view, and each keypoint back-projected onto the surface it shows.
  std::vector<Features> features(num_images);
  std::vector<std::vector<Hit>> hits(num_images);
  std::vector<std::vector<std::uint8_t>> hit_ok(num_images);
  parallel.label = "synth: SIFT on training views";
  ParallelFor(
      num_images,
      [&](std::size_t i) {
        auto extractor = CreateFeatureExtractor(options.extractor);
        extractor->Extract(gray_images[i], &features[i]);
        hits[i].resize(features[i].size());
        hit_ok[i].resize(features[i].size());
        for (std::size_t k = 0; k < features[i].size(); ++k) {
          const Keypoint& kp = features[i].keypoints[k];
          hit_ok[i][k] =
              CastPixelRay(scene, camera, poses[i], Eigen::Vector2d(kp.x, kp.y), &hits[i][k]);
        }
      },
      parallel);

  // Candidate points: back-projections, one per neighbourhood of merge_distance on a face.
  struct Candidate {
    Eigen::Vector3d point, normal;
    Hit hit;
  };
  std::vector<Candidate> candidates;
  std::unordered_map<std::uint64_t, std::vector<std::size_t>> cells;
  const double r = options.merge_distance;
  for (std::size_t i = 0; i < num_images; ++i) {
    for (std::size_t k = 0; k < hits[i].size(); ++k) {
      if (!hit_ok[i][k]) continue;
      const Hit& h = hits[i][k];
      bool near = false;
      for (int dx = -1; dx <= 1 && !near; ++dx) {
        for (int dy = -1; dy <= 1 && !near; ++dy) {
          for (int dz = -1; dz <= 1 && !near; ++dz) {
            auto it = cells.find(CellKey(h.point, r, dx, dy, dz));
            if (it == cells.end()) continue;
            for (std::size_t c : it->second) {
              if (candidates[c].hit.SurfaceId() == h.SurfaceId() &&
                  (candidates[c].point - h.point).norm() < r) {
                near = true;
                break;
              }
            }
          }
        }
      }
      if (near) continue;
      cells[CellKey(h.point, r)].push_back(candidates.size());
      candidates.push_back({h.point, h.normal, h});
    }
  }

  // Every view that sees a candidate and has a keypoint close to its projection.
  struct Observation {
    std::uint32_t image;
    std::uint32_t keypoint;
    double distance;
  };
  std::vector<KeypointGrid> grids;
  for (std::size_t i = 0; i < num_images; ++i) {
    grids.emplace_back(features[i].keypoints, camera.width, camera.height,
                       std::max(2.0, options.max_reprojection_px));
  }
  std::vector<std::vector<Observation>> observations(candidates.size());
  const CameraDomain domain = camera.Domain();
  parallel.label = "synth: tracks";
  ParallelFor(
      candidates.size(),
      [&](std::size_t c) {
        for (std::size_t i = 0; i < num_images; ++i) {
          if (!Visible(scene, camera, domain, poses[i], candidates[c].point,
                       candidates[c].normal)) {
            continue;
          }
          const Eigen::Vector2d uv = camera.ImageFromCam(poses[i] * candidates[c].point);
          const std::int32_t k = grids[i].Nearest(uv.x(), uv.y(), options.max_reprojection_px);
          if (k >= 0) {
            const Keypoint& kp = features[i].keypoints[static_cast<std::size_t>(k)];
            observations[c].push_back({static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(k),
                                       std::hypot(kp.x - uv.x(), kp.y - uv.y())});
          }
        }
      },
      parallel);

  // A keypoint belongs to the candidate that projects closest to it (lowest index on ties).
  std::vector<std::vector<std::pair<double, std::int64_t>>> owner(num_images);
  for (std::size_t i = 0; i < num_images; ++i) {
    owner[i].assign(features[i].size(), {std::numeric_limits<double>::infinity(), -1});
  }
  for (std::size_t c = 0; c < candidates.size(); ++c) {
    for (const Observation& o : observations[c]) {
      auto& slot = owner[o.image][o.keypoint];
      if (o.distance < slot.first) slot = {o.distance, static_cast<std::int64_t>(c)};
    }
  }

  Reconstruction rec;
  rec.cameras[1] = camera;
  for (std::size_t i = 0; i < num_images; ++i) {
    Image& image = rec.images[static_cast<std::uint32_t>(i + 1)];
    image.id = static_cast<std::uint32_t>(i + 1);
    image.camera_id = 1;
    image.name = names[i];
    image.cam_from_world = poses[i];
    for (const Keypoint& kp : features[i].keypoints) {
      image.points2d.push_back({Eigen::Vector2d(kp.x, kp.y), -1});
    }
  }
  for (std::size_t c = 0; c < candidates.size(); ++c) {
    std::vector<const Observation*> kept;
    for (const Observation& o : observations[c]) {
      if (owner[o.image][o.keypoint].second == static_cast<std::int64_t>(c)) kept.push_back(&o);
    }
    if (static_cast<int>(kept.size()) < options.min_views) continue;
    Point3D p;
    p.id = rec.points.size() + 1;
    p.xyz = candidates[c].point;
    p.rgb = RgbFromBgr(scene.Shade(candidates[c].hit));
    double error = 0;
    for (const Observation* o : kept) {
      p.track.push_back({o->image + 1, o->keypoint});
      rec.images[o->image + 1].points2d[o->keypoint].point3d_id = static_cast<std::int64_t>(p.id);
      error += o->distance;
    }
    p.error = error / static_cast<double>(kept.size());
    rec.points.push_back(std::move(p));
    rec.normals.push_back(candidates[c].normal);
  }
  rec.normal_source = NormalSource::kInput;
  rec.source = "sextant synth";
  return rec;
}

}  // namespace sextant::synth
