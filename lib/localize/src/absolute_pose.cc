#include "sextant/localize/absolute_pose.h"

#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include "robust_pose.h"
#include "sextant/core/error.h"
#include "sextant/localize/p3p.h"

namespace sextant {

void PoseEstimationOptions::Check() const {
  auto fail = [](const std::string& what) { throw InputError("pose estimation option " + what); };
  if (!(max_error_px > 0)) fail(fmt::format("max_error_px must be > 0, got {}", max_error_px));
  if (!(confidence > 0 && confidence < 1)) fail("confidence must be in (0, 1)");
  if (min_iterations < 1 || max_iterations < min_iterations) {
    fail("iterations: need 1 <= min_iterations <= max_iterations");
  }
  if (!(robust_scale_px > 0)) fail("robust_scale_px must be > 0");
  if (refinement_iterations < 0) fail("refinement_iterations must be >= 0");
  if (min_inliers_weak < 4 || min_inliers_ok < min_inliers_weak) {
    fail("need 4 <= min_inliers_weak <= min_inliers_ok");
  }
  if (!(max_rms_ok_px > 0)) fail("max_rms_ok_px must be > 0");
  if (!(rms_ok_per_map_error >= 0 && rms_ok_per_map_error < 100)) {
    fail(fmt::format("rms_ok_per_map_error must be in [0, 100), got {}", rms_ok_per_map_error));
  }
  if (!(guided_min_inlier_ratio >= 0 && guided_min_inlier_ratio < 1)) {
    fail(fmt::format("guided_min_inlier_ratio must be in [0, 1), got {}", guided_min_inlier_ratio));
  }
}

std::string_view PoseVerdictName(PoseVerdict verdict) {
  switch (verdict) {
    case PoseVerdict::kOk:
      return "ok";
    case PoseVerdict::kWeak:
      return "weak";
    case PoseVerdict::kLost:
      return "lost";
  }
  return "?";
}

AbsolutePoseEstimator::AbsolutePoseEstimator(const PoseEstimationOptions& options,
                                             std::size_t capacity)
    : options_(options), rng_state_(options.seed | 1) {
  options_.Check();
  indices_.reserve(capacity);
}

namespace {

// One camera's correspondences, pose cam_from_world (a robust_pose Problem).
struct CameraProblem {
  std::span<const BearingObservation> x;
  std::span<const Eigen::Vector3d> X;

  std::size_t size() const { return x.size(); }
  double SquaredError(const Rigid3& pose, std::size_t i) const {
    return robust_pose::SquaredPixelError(x[i], pose * X[i]);
  }
  // Residual (pixels) and its Jacobian with respect to [w, dt] (left perturbation).
  bool Linearize(const Rigid3& pose, std::size_t i, Eigen::Vector2d* residual,
                 Eigen::Matrix<double, 2, 6>* jacobian) const {
    const Eigen::Vector3d rotated = pose.rotation * X[i];
    Eigen::Matrix<double, 2, 3> d_residual;
    if (!robust_pose::PixelResidual(x[i], rotated + pose.translation, residual, &d_residual)) {
      return false;
    }
    jacobian->leftCols<3>() = d_residual * -robust_pose::Skew(rotated);  // d p / d w = -[R X]x
    jacobian->rightCols<3>() = d_residual;
    return true;
  }
};

}  // namespace

bool ObservePixel(const Camera& camera, const CameraDomain& domain, const Eigen::Vector2d& pixel,
                  BearingObservation* observation) {
  if (!camera.Unproject(pixel, domain, &observation->ray)) return false;
  observation->jacobian = camera.ImageFromCamJacobian(observation->ray);
  return observation->jacobian.allFinite();
}

BearingObservation PinholeObservation(const Eigen::Vector2d& normalized, double fx, double fy) {
  BearingObservation o;
  o.ray = normalized.homogeneous().normalized();
  const double iz = 1 / o.ray.z();
  o.jacobian << fx * iz, 0, -fx * o.ray.x() * iz * iz, 0, fy * iz, -fy * o.ray.y() * iz * iz;
  return o;
}

Rigid3 AbsolutePoseEstimator::Refine(std::span<const BearingObservation> x,
                                     std::span<const Eigen::Vector3d> X, Rigid3 pose,
                                     double scale) const {
  return robust_pose::Refine(CameraProblem{x, X}, pose, scale, options_.refinement_iterations);
}

bool AbsolutePoseEstimator::Estimate(std::span<const BearingObservation> x,
                                     std::span<const Eigen::Vector3d> X, PoseEstimate* estimate,
                                     std::vector<std::uint8_t>* inliers, double min_inlier_ratio) {
  *estimate = PoseEstimate{};
  const std::size_t n = x.size();
  if (inliers) inliers->assign(n, 0);
  if (n < 4 || X.size() != n) return false;

  const CameraProblem problem{x, X};
  std::array<Eigen::Vector3d, 3> bearings, sample_points;
  const robust_pose::RansacResult ransac = robust_pose::LoRansac<4>(
      problem, options_, &rng_state_, &indices_,
      [&](const std::array<std::size_t, 3>& sample, std::array<Rigid3, 4>* candidates) {
        for (std::size_t k = 0; k < 3; ++k) {
          bearings[k] = x[sample[k]].ray;
          sample_points[k] = X[sample[k]];
        }
        return SolveP3P(bearings, sample_points, candidates);
      },
      min_inlier_ratio);
  estimate->iterations = ransac.iterations;
  if (ransac.inliers < 4) return false;

  const Rigid3 best = robust_pose::RefineOnInliers(problem, options_, ransac.pose, &indices_);
  const robust_pose::Fit fit =
      robust_pose::Judge(problem, options_, best, inliers, [](std::size_t) {});
  estimate->cam_from_world = best;
  estimate->covariance = fit.covariance;
  estimate->num_inliers = fit.num_inliers;
  estimate->rms_error_px = fit.rms_error_px;
  estimate->verdict = fit.verdict;
  return estimate->verdict != PoseVerdict::kLost;
}

}  // namespace sextant
