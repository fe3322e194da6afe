#include "sextant/localize/generalized_pose.h"

#include <fmt/format.h>

#include <utility>

#include "robust_pose.h"
#include "sextant/core/error.h"
#include "sextant/localize/gp3p.h"

namespace sextant {
namespace {

// A rig's correspondences, pose body_from_world (a robust_pose Problem).
struct RigProblem {
  std::span<const BearingObservation> x;
  std::span<const std::uint8_t> camera;
  std::span<const Eigen::Vector3d> X;
  const Rigid3* cam_from_body;

  std::size_t size() const { return x.size(); }
  double SquaredError(const Rigid3& pose, std::size_t i) const {
    return robust_pose::SquaredPixelError(x[i], cam_from_body[camera[i]] * (pose * X[i]));
  }
  // Residual (pixels) and its Jacobian with respect to [w, dt] of the body pose (left
  // perturbation, body frame): the camera point is R_cb (exp(w) R X + t + dt) + t_cb.
  bool Linearize(const Rigid3& pose, std::size_t i, Eigen::Vector2d* residual,
                 Eigen::Matrix<double, 2, 6>* jacobian) const {
    const Rigid3& extrinsics = cam_from_body[camera[i]];
    const Eigen::Vector3d rotated = pose.rotation * X[i];
    Eigen::Matrix<double, 2, 3> d_residual;
    if (!robust_pose::PixelResidual(x[i], extrinsics * (rotated + pose.translation), residual,
                                    &d_residual)) {
      return false;
    }
    const Eigen::Matrix<double, 2, 3> d_body = d_residual * extrinsics.rotation.toRotationMatrix();
    jacobian->leftCols<3>() = d_body * -robust_pose::Skew(rotated);
    jacobian->rightCols<3>() = d_body;
    return true;
  }
};

}  // namespace

GeneralizedPoseEstimator::GeneralizedPoseEstimator(const PoseEstimationOptions& options,
                                                   std::vector<Rigid3> cam_from_body,
                                                   std::size_t capacity)
    : options_(options), cam_from_body_(std::move(cam_from_body)), rng_state_(options.seed | 1) {
  options_.Check();
  if (cam_from_body_.empty() || cam_from_body_.size() > kMaxRigCameras) {
    throw InputError(
        fmt::format("a rig needs 1 to {} cameras, got {}", kMaxRigCameras, cam_from_body_.size()));
  }
  body_from_cam_.reserve(cam_from_body_.size());
  for (const Rigid3& camera : cam_from_body_) body_from_cam_.push_back(camera.Inverse());
  indices_.reserve(capacity);
}

Rigid3 GeneralizedPoseEstimator::Refine(std::span<const BearingObservation> x,
                                        std::span<const std::uint8_t> cameras,
                                        std::span<const Eigen::Vector3d> X, Rigid3 pose,
                                        double scale) const {
  return robust_pose::Refine(RigProblem{x, cameras, X, cam_from_body_.data()}, pose, scale,
                             options_.refinement_iterations);
}

bool GeneralizedPoseEstimator::Estimate(std::span<const BearingObservation> x,
                                        std::span<const std::uint8_t> cameras,
                                        std::span<const Eigen::Vector3d> X,
                                        GeneralizedPoseEstimate* estimate,
                                        std::vector<std::uint8_t>* inliers) {
  *estimate = GeneralizedPoseEstimate{};
  const std::size_t n = x.size();
  if (inliers) inliers->assign(n, 0);
  if (n < 4 || X.size() != n || cameras.size() != n) return false;
  for (const std::uint8_t camera : cameras) {
    if (camera >= cam_from_body_.size()) return false;
  }

  const RigProblem problem{x, cameras, X, cam_from_body_.data()};
  std::array<Eigen::Vector3d, 3> origins, directions, sample_points;
  const robust_pose::RansacResult ransac = robust_pose::LoRansac<8>(
      problem, options_, &rng_state_, &indices_,
      [&](const std::array<std::size_t, 3>& sample, std::array<Rigid3, 8>* candidates) {
        for (std::size_t k = 0; k < 3; ++k) {
          const Rigid3& body_from_cam = body_from_cam_[cameras[sample[k]]];
          origins[k] = body_from_cam.translation;
          directions[k] = body_from_cam.rotation * x[sample[k]].ray;
          sample_points[k] = X[sample[k]];
        }
        return SolveGP3P(origins, directions, sample_points, candidates);
      });
  estimate->iterations = ransac.iterations;
  if (ransac.inliers < 4) return false;

  const Rigid3 best = robust_pose::RefineOnInliers(problem, options_, ransac.pose, &indices_);
  const robust_pose::Fit fit =
      robust_pose::Judge(problem, options_, best, inliers,
                         [&](std::size_t i) { ++estimate->camera_inliers[cameras[i]]; });
  estimate->body_from_world = best;
  estimate->covariance = fit.covariance;
  estimate->num_inliers = fit.num_inliers;
  estimate->rms_error_px = fit.rms_error_px;
  estimate->verdict = fit.verdict;
  return estimate->verdict != PoseVerdict::kLost;
}

}  // namespace sextant
