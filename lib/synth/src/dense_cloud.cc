#include <algorithm>

#include "colour.h"
#include "sextant/core/parallel.h"
#include "sextant/synth/dataset.h"

namespace sextant::synth {

PointCloud MakeDenseCloud(const Scene& scene, const Camera& camera,
                          const std::vector<Rigid3>& poses, double spacing, int min_views,
                          int num_threads) {
  // Grid samples at cell centres of every face but the downward ones; the floor and walls,
  // larger and farther, more sparsely.
  struct Sample {
    int box, face;
    Eigen::Vector2d uv;
  };
  std::vector<Sample> samples;
  for (int b = 0; b < static_cast<int>(scene.boxes.size()); ++b) {
    const SurfaceKind kind = scene.boxes[static_cast<std::size_t>(b)].kind;
    const double step =
        (kind == SurfaceKind::kFloor || kind == SurfaceKind::kWall) ? 4 * spacing : spacing;
    for (int f = 0; f < 5; ++f) {
      const Eigen::Vector2d size = scene.FaceSize(b, f);
      const int nu = std::max(1, static_cast<int>(size.x() / step));
      const int nv = std::max(1, static_cast<int>(size.y() / step));
      for (int v = 0; v < nv; ++v) {
        for (int u = 0; u < nu; ++u) {
          samples.push_back({b, f, {(u + 0.5) * size.x() / nu, (v + 0.5) * size.y() / nv}});
        }
      }
    }
  }
  std::vector<std::uint8_t> keep(samples.size(), 0);
  const CameraDomain domain = camera.Domain();
  constexpr std::size_t kChunk = 4096;
  ParallelOptions parallel;
  parallel.num_threads = num_threads;
  ParallelFor((samples.size() + kChunk - 1) / kChunk,
              [&](std::size_t chunk) {
                for (std::size_t s = chunk * kChunk;
                     s < std::min(samples.size(), (chunk + 1) * kChunk); ++s) {
                  const Sample& sample = samples[s];
                  const Eigen::Vector3d p = scene.FacePoint(sample.box, sample.face, sample.uv);
                  const Eigen::Vector3d n = scene.FaceNormal(sample.box, sample.face);
                  int seen = 0;
                  for (std::size_t i = 0; i < poses.size() && seen < min_views; ++i) {
                    if (Visible(scene, camera, domain, poses[i], p, n)) ++seen;
                  }
                  keep[s] = seen >= min_views;
                }
              },
              parallel);
  PointCloud cloud;
  for (std::size_t s = 0; s < samples.size(); ++s) {
    if (!keep[s]) continue;
    Hit hit;
    hit.box = samples[s].box;
    hit.face = samples[s].face;
    hit.uv = samples[s].uv;
    hit.point = scene.FacePoint(hit.box, hit.face, hit.uv);
    hit.normal = scene.FaceNormal(hit.box, hit.face);
    cloud.positions.push_back(hit.point);
    cloud.normals.push_back(hit.normal);
    cloud.colors.push_back(RgbFromBgr(scene.Shade(hit)));
  }
  return cloud;
}

}  // namespace sextant::synth
