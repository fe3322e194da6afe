#include "sextant/synth/render.h"

#include <algorithm>
#include <cmath>

#include "sextant/core/error.h"
#include "sextant/core/parallel.h"
#include "sextant/synth/random.h"

namespace sextant::synth {

void RenderOptions::Check() const {
  if (supersample < 1 || supersample > 8) throw InputError("supersample must be in [1, 8]");
  if (!(noise_sigma >= 0 && noise_sigma <= 100)) {
    throw InputError("noise_sigma must be in [0, 100] grey levels");
  }
  if (num_threads < 0) throw InputError("num_threads must be >= 0");
}

namespace {

// The ray through a pixel, scaled so that the hit's t is the depth: z = 1 for a perspective
// camera, unit length (t the range) for a fisheye one, whose rays reach behind the image plane.
Eigen::Vector3d CamDirection(const Camera& camera, const Eigen::Vector2d& pixel) {
  const Eigen::Vector3d ray = camera.CamRayFromImage(pixel);
  return camera.IsFisheye() ? ray : Eigen::Vector3d(ray / ray.z());
}

}  // namespace

void PixelRay(const Camera& camera, const Rigid3& cam_from_world, const Eigen::Vector2d& pixel,
              Eigen::Vector3d* origin, Eigen::Vector3d* direction) {
  *origin = cam_from_world.Centre();
  *direction = cam_from_world.rotation.conjugate() * CamDirection(camera, pixel);
}

bool CastPixelRay(const Scene& scene, const Camera& camera, const Rigid3& cam_from_world,
                  const Eigen::Vector2d& pixel, Hit* hit) {
  Eigen::Vector3d origin, direction;
  PixelRay(camera, cam_from_world, pixel, &origin, &direction);
  return scene.Intersect(origin, direction, hit);
}

cv::Mat RenderImage(const Scene& scene, const Camera& camera, std::span<const Rigid3> poses,
                    const RenderOptions& options) {
  options.Check();
  if (poses.empty()) throw InputError("RenderImage needs at least one pose");
  const int n = options.supersample;
  const int samples = n * n;
  cv::Mat image(camera.height, camera.width, CV_8UC3);
  // World-from-camera rotations and centres, once per pose.
  std::vector<Eigen::Matrix3d> world_from_cam;
  std::vector<Eigen::Vector3d> centres;
  for (const Rigid3& pose : poses) {
    world_from_cam.push_back(pose.rotation.conjugate().toRotationMatrix());
    centres.push_back(pose.Centre());
  }
  const int num_poses = static_cast<int>(poses.size());
  auto render_row = [&](std::size_t row) {
    const int y = static_cast<int>(row);
    auto* out = image.ptr<cv::Vec3b>(y);
    Rng noise(HashMix(options.noise_seed, row));
    for (int x = 0; x < camera.width; ++x) {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (int s = 0; s < samples; ++s) {
        // Regular sub-pixel grid centred on the pixel centre (x, y).
        const Eigen::Vector2d pixel(x + ((s % n) + 0.5) / n - 0.5, y + ((s / n) + 0.5) / n - 0.5);
        // Each pixel cycles through the poses, offset by position so that the time of a sample
        // is not tied to its place in the pixel.
        const int p = (s + 7 * x + 13 * y) % num_poses;
        const Eigen::Vector3d direction =
            world_from_cam[static_cast<std::size_t>(p)] * CamDirection(camera, pixel);
        Hit hit;
        sum += scene.Intersect(centres[static_cast<std::size_t>(p)], direction, &hit)
                   ? scene.Shade(hit)
                   : scene.Background();
      }
      sum *= 255.0 / samples;
      const double grain = options.noise_sigma > 0 ? options.noise_sigma : 0.0;
      for (int k = 0; k < 3; ++k) {
        double v = sum[k];
        if (grain > 0) v += grain * noise.Normal();
        out[x][k] = static_cast<std::uint8_t>(std::clamp(std::floor(v + 0.5), 0.0, 255.0));
      }
    }
  };
  if (options.num_threads == 1) {
    for (int y = 0; y < camera.height; ++y) render_row(static_cast<std::size_t>(y));
  } else {
    ParallelOptions parallel;
    parallel.num_threads = options.num_threads;
    ParallelFor(static_cast<std::size_t>(camera.height), render_row, parallel);
  }
  return image;
}

GeometryImage RenderGeometry(const Scene& scene, const Camera& camera,
                             const Rigid3& cam_from_world) {
  GeometryImage g;
  g.width = camera.width;
  g.height = camera.height;
  const std::size_t size = static_cast<std::size_t>(g.width) * g.height;
  g.depth.assign(size, 0.0);
  g.surface.assign(size, -1);
  g.points.assign(size, Eigen::Vector3d::Zero());
  for (int y = 0; y < g.height; ++y) {
    for (int x = 0; x < g.width; ++x) {
      Hit hit;
      if (!CastPixelRay(scene, camera, cam_from_world, Eigen::Vector2d(x, y), &hit)) continue;
      const std::size_t i = g.Index(x, y);
      g.depth[i] = hit.t;
      g.surface[i] = hit.SurfaceId();
      g.points[i] = hit.point;
    }
  }
  return g;
}

}  // namespace sextant::synth
