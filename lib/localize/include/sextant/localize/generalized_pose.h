// The body pose of a rig of cameras with known extrinsics from one synchronised frame set: every
// camera's 2D-3D correspondences in one generalized absolute pose. LO-RANSAC over minimal gP3P
// samples drawn across all cameras, then Levenberg-Marquardt of the body pose over every
// camera's inliers with a robust loss, a 6x6 covariance and a verdict, by the rules and options
// of the single-camera AbsolutePoseEstimator. Buffers are sized at construction; Estimate()
// allocates nothing when the correspondences fit, and reports failure as a value.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "sextant/core/rigid3.h"
#include "sextant/localize/absolute_pose.h"

namespace sextant {

inline constexpr std::size_t kMaxRigCameras = 8;

struct GeneralizedPoseEstimate {
  Rigid3 body_from_world;
  // Covariance of [rotation (rad, a perturbation exp(w) applied on the left, body frame),
  // translation (world units, body frame)], as PoseEstimate's with the body for the camera.
  Matrix6d covariance = Matrix6d::Zero();
  int num_inliers = 0;      // over all cameras
  double rms_error_px = 0;  // over all inliers, each in its own camera's pixels
  int iterations = 0;       // RANSAC hypotheses drawn
  PoseVerdict verdict = PoseVerdict::kLost;
  std::array<int, kMaxRigCameras> camera_inliers{};  // inliers of each camera
};

class GeneralizedPoseEstimator {
 public:
  // `cam_from_body`: each camera's extrinsics, 1 to kMaxRigCameras of them (else InputError).
  // `capacity`: the largest number of correspondences Estimate() will see without allocating.
  GeneralizedPoseEstimator(const PoseEstimationOptions& options, std::vector<Rigid3> cam_from_body,
                           std::size_t capacity);

  // Correspondence i is observations[i] (a bearing and pixel Jacobian in the frame of camera
  // cameras[i]) of the world point points[i]. A camera may have no correspondences. Returns
  // false (verdict lost) when no pose with enough support exists, the spans differ in length or
  // a camera index is out of range. `inliers` (optional) receives one flag per correspondence.
  bool Estimate(std::span<const BearingObservation> observations,
                std::span<const std::uint8_t> cameras, std::span<const Eigen::Vector3d> points,
                GeneralizedPoseEstimate* estimate, std::vector<std::uint8_t>* inliers = nullptr);

  // Levenberg-Marquardt of the body pose on all the given correspondences (Cauchy loss of
  // scale robust_scale_px). The spans must agree and the camera indices be valid.
  Rigid3 Refine(std::span<const BearingObservation> observations,
                std::span<const std::uint8_t> cameras, std::span<const Eigen::Vector3d> points,
                Rigid3 body_from_world, double robust_scale_px) const;

  const PoseEstimationOptions& options() const { return options_; }
  std::size_t num_cameras() const { return cam_from_body_.size(); }
  // Restarts RANSAC's random sequence (repeated estimates on the same correspondences).
  void Reseed(std::uint64_t seed) { rng_state_ = seed | 1; }

 private:
  PoseEstimationOptions options_;
  std::vector<Rigid3> cam_from_body_;
  std::vector<Rigid3> body_from_cam_;
  std::uint64_t rng_state_;
  std::vector<std::uint32_t> indices_;  // of the inliers being refined
};

}  // namespace sextant
