#include "sextant/core/pixel_convention.h"
#include "sextant/synth/dataset.h"

namespace sextant::synth {

bool Visible(const Scene& scene, const Camera& camera, const Rigid3& cam_from_world,
             const Eigen::Vector3d& point, const Eigen::Vector3d& normal) {
  const Eigen::Vector3d in_cam = cam_from_world * point;
  if (in_cam.z() <= 1e-6) return false;
  const Eigen::Vector2d uv = camera.ImageFromCam(in_cam);
  if (!InsideImage(uv.x(), uv.y(), camera.width, camera.height)) return false;
  // Strong distortion folds over beyond some radius: there the projection is not what the
  // pixel shows.
  if (camera.HasDistortion() &&
      (camera.NormalizedFromImage(uv) - in_cam.hnormalized()).norm() > 1e-6) {
    return false;
  }
  const Eigen::Vector3d centre = cam_from_world.Centre();
  if (normal.dot(centre - point) <= 0) return false;
  Hit hit;
  // The ray from the centre reaches the point at t = 1; anything met clearly before hides it.
  return !scene.Intersect(centre, point - centre, &hit) || hit.t > 1 - 1e-6;
}

}  // namespace sextant::synth
