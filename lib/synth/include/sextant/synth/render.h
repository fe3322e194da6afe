// Ray-cast rendering of a Scene through a Sextant camera.
//
// A pixel (u, v) in Sextant's convention (pixel (0,0) is the centre of the top-left pixel) looks
// along the ray through Camera::NormalizedFromImage(u, v), so distortion is rendered exactly: a
// 3D point projected with Camera::ImageFromCam lands on the pixel that shows it. Poses are
// cam_from_world, camera axes x right, y down, z forward.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <span>
#include <vector>

#include "sextant/core/camera.h"
#include "sextant/core/rigid3.h"
#include "sextant/synth/scene.h"

namespace sextant::synth {

struct RenderOptions {
  // n x n regular sub-pixel samples per pixel, averaged (anti-aliasing, so that SIFT sees
  // photograph-like edges).
  int supersample = 3;
  // Gaussian sensor noise in grey levels (0-255), from a generator seeded by noise_seed and row.
  double noise_sigma = 0;
  std::uint64_t noise_seed = 0;
  int num_threads = 1;  // rows rendered in parallel; 0: one per core

  void Check() const;  // throws InputError naming the field
};

// The world ray through a pixel position: origin at the camera centre, direction scaled so
// that its camera-frame z is 1 (the ray parameter of a hit is then its depth).
void PixelRay(const Camera& camera, const Rigid3& cam_from_world, const Eigen::Vector2d& pixel,
              Eigen::Vector3d* origin, Eigen::Vector3d* direction);

// Casts the ray through a pixel position; the hit's t is the depth (camera z) of the point.
bool CastPixelRay(const Scene& scene, const Camera& camera, const Rigid3& cam_from_world,
                  const Eigen::Vector2d& pixel, Hit* hit);

// Renders a BGR 8-bit image. With several poses (motion blur over the exposure), sub-pixel
// sample s of a pixel uses one of them, each pixel cycling through all of them; they should be
// at most supersample^2.
cv::Mat RenderImage(const Scene& scene, const Camera& camera, std::span<const Rigid3> poses,
                    const RenderOptions& options);

// The exact geometry seen through each pixel centre.
struct GeometryImage {
  int width = 0, height = 0;
  std::vector<double> depth;          // camera z, 0 where the ray meets nothing
  std::vector<std::int32_t> surface;  // Hit::SurfaceId(), -1 where the ray meets nothing
  std::vector<Eigen::Vector3d> points;
  std::size_t Index(int x, int y) const { return static_cast<std::size_t>(y) * width + x; }
};
GeometryImage RenderGeometry(const Scene& scene, const Camera& camera,
                             const Rigid3& cam_from_world);

}  // namespace sextant::synth
