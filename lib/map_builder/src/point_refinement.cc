#include "point_refinement.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <numbers>

namespace sextant {

namespace {

// Sum of squared reprojection errors and the largest one; infinite when a view is behind.
struct Fit {
  double sum_squared = 0;
  double max_squared = 0;
};

Fit Evaluate(const Eigen::Vector3d& x, std::span<const KeypointObservation> observations,
             std::span<const TrainingImage> images) {
  Fit fit;
  for (const KeypointObservation& o : observations) {
    const TrainingImage& image = images[o.image_index];
    const Eigen::Vector3d p = image.cam_from_world * x;
    if (!(p.z() > 0)) return {HUGE_VAL, HUGE_VAL};
    const double e2 = (image.camera.ImageFromCam(p) - Eigen::Vector2d(o.x, o.y)).squaredNorm();
    fit.sum_squared += e2;
    fit.max_squared = std::max(fit.max_squared, e2);
  }
  return fit;
}

double WidestAngleRad(const Eigen::Vector3d& x, std::span<const KeypointObservation> observations,
                      std::span<const TrainingImage> images) {
  double min_cos = 1;
  for (std::size_t a = 0; a < observations.size(); ++a) {
    const Eigen::Vector3d ra =
        (x - images[observations[a].image_index].cam_from_world.Centre()).normalized();
    for (std::size_t b = a + 1; b < observations.size(); ++b) {
      const Eigen::Vector3d rb =
          (x - images[observations[b].image_index].cam_from_world.Centre()).normalized();
      min_cos = std::min(min_cos, ra.dot(rb));
    }
  }
  return std::acos(std::clamp(min_cos, -1.0, 1.0));
}

}  // namespace

Eigen::Vector3d RefineToObservations(const Eigen::Vector3d& position,
                                     std::span<const KeypointObservation> observations,
                                     std::span<const TrainingImage> images,
                                     const PointRefinementOptions& options) {
  if (observations.size() < 2) return position;
  const double min_angle = options.min_triangulation_angle_deg * std::numbers::pi / 180;
  if (WidestAngleRad(position, observations, images) < min_angle) return position;
  const Fit start = Evaluate(position, observations, images);
  if (!std::isfinite(start.sum_squared)) return position;

  constexpr int kIterations = 10;
  Eigen::Vector3d x = position;
  Fit fit = start;
  for (int iteration = 0; iteration < kIterations; ++iteration) {
    Eigen::Matrix3d normal = Eigen::Matrix3d::Zero();
    Eigen::Vector3d gradient = Eigen::Vector3d::Zero();
    for (const KeypointObservation& o : observations) {
      const TrainingImage& image = images[o.image_index];
      const Eigen::Vector3d p = image.cam_from_world * x;
      const Eigen::Vector2d r = image.camera.ImageFromCam(p) - Eigen::Vector2d(o.x, o.y);
      const Eigen::Matrix<double, 2, 3> j =
          image.camera.ImageFromCamJacobian(p) * image.cam_from_world.rotation.toRotationMatrix();
      normal += j.transpose() * j;
      gradient += j.transpose() * r;
    }
    const Eigen::Vector3d step = normal.ldlt().solve(-gradient);
    if (!step.allFinite()) break;
    const Fit next = Evaluate(x + step, observations, images);
    if (!(next.sum_squared < fit.sum_squared)) break;
    x += step;
    fit = next;
    if (step.norm() < 1e-9 * (1 + x.norm())) break;
  }
  const double max_error2 = options.max_error_px * options.max_error_px;
  if (!(fit.sum_squared < start.sum_squared) || fit.max_squared > max_error2) return position;
  return x;
}

}  // namespace sextant
