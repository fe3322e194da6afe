#include "sextant/core/pixel_convention.h"
#include "sextant/synth/dataset.h"

namespace sextant::synth {

bool Visible(const Scene& scene, const Camera& camera, const CameraDomain& domain,
             const Rigid3& cam_from_world, const Eigen::Vector3d& point,
             const Eigen::Vector3d& normal) {
  const Eigen::Vector3d in_cam = cam_from_world * point;
  if (!camera.IsFisheye() && in_cam.z() <= 1e-6) return false;
  // Beyond the domain strong distortion folds over: there the projection is not what the pixel
  // shows.
  Eigen::Vector2d uv;
  if (!camera.Project(in_cam, domain, &uv)) return false;
  if (!InsideImage(uv.x(), uv.y(), camera.width, camera.height)) return false;
  const Eigen::Vector3d centre = cam_from_world.Centre();
  if (normal.dot(centre - point) <= 0) return false;
  Hit hit;
  // The ray from the centre reaches the point at t = 1; anything met clearly before hides it.
  return !scene.Intersect(centre, point - centre, &hit) || hit.t > 1 - 1e-6;
}

}  // namespace sextant::synth
