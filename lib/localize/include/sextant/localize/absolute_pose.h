// Camera pose from 2D-3D correspondences: RANSAC over minimal P3P samples with local
// optimisation, then Levenberg-Marquardt over all inliers with a robust loss, a 6x6 covariance
// and a verdict. Buffers are sized at construction; Estimate() allocates nothing when the
// correspondences fit, and reports failure as a value.
//
// The 2D side is a bearing (the keypoint's unit ray) with the camera model's Jacobian at it, so
// that one solver serves every model, fisheye lenses beyond 180 degrees included, and errors
// stay in pixels: a point p seen along the ray b is off by J(b) p / (b . p) pixels, to first
// order (Camera::ImageFromCamJacobian).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "sextant/core/camera.h"
#include "sextant/core/rigid3.h"

namespace sextant {

// One keypoint as the pose solver sees it.
struct BearingObservation {
  Eigen::Vector3d ray;                   // unit, camera frame
  Eigen::Matrix<double, 2, 3> jacobian;  // d pixel / d camera point, at `ray`
};

// The observation of a pixel of `camera`; false outside the model's domain. Allocates nothing.
bool ObservePixel(const Camera& camera, const CameraDomain& domain, const Eigen::Vector2d& pixel,
                  BearingObservation* observation);
// A pinhole observation of normalized coordinates (x/z, y/z) with focal lengths fx, fy, for
// tests and benchmarks that have no camera.
BearingObservation PinholeObservation(const Eigen::Vector2d& normalized, double fx, double fy);

struct PoseEstimationOptions {
  double max_error_px = 4.0;   // inlier threshold on the reprojection error, pixels
  double confidence = 0.9999;  // RANSAC stops when an all-inlier sample was this likely drawn
  int min_iterations = 20;
  int max_iterations = 10000;
  double robust_scale_px = 1.0;    // Cauchy loss scale of the final refinement, pixels
  int refinement_iterations = 30;  // Levenberg-Marquardt iterations, at most
  std::uint64_t seed = 0x5eca7;    // RANSAC's sampling is deterministic for a given seed
  // Verdict (documented in docs/localization.md): ok needs min_inliers_ok inliers and an RMS
  // reprojection error of at most max_rms_ok_px; weak needs min_inliers_weak; else lost.
  int min_inliers_ok = 30;
  int min_inliers_weak = 12;
  double max_rms_ok_px = 2.0;
  // Applied by the Localizer, not here: with a map, max_rms_ok_px becomes at least this times
  // the map's error level (KeypointMap::observation_rms_px). A map triangulated from given poses
  // reprojects 1-2 px off its own keypoints, and a correct pose cannot fit it better. 0: off.
  double rms_ok_per_map_error = 1.5;
  // Applied by the Localizer to the guided attempt: RANSAC draws only the hypotheses that find a
  // pose whose inliers are at least this share of the matches (585 at 0.25). Guided matches from
  // a good prediction are mostly inliers; from a wrong one (a jump, a fast turn) they are mostly
  // wrong, and 10,000 hypotheses on them cost tens of milliseconds before global matching on the
  // same frame finds the pose. 0: no cap beyond max_iterations.
  double guided_min_inlier_ratio = 0.25;

  void Check() const;  // throws InputError naming the field
};

enum class PoseVerdict : std::uint8_t { kOk, kWeak, kLost };
std::string_view PoseVerdictName(PoseVerdict verdict);

using Matrix6d = Eigen::Matrix<double, 6, 6>;

struct PoseEstimate {
  Rigid3 cam_from_world;
  // Covariance of [rotation (rad, a perturbation exp(w) applied on the left, camera frame),
  // translation (world units, camera frame)], from the inliers' Jacobian at the optimum scaled
  // by the residuals' variance.
  Matrix6d covariance = Matrix6d::Zero();
  int num_inliers = 0;
  double rms_error_px = 0;  // over the inliers
  int iterations = 0;       // RANSAC hypotheses drawn
  PoseVerdict verdict = PoseVerdict::kLost;
};

class AbsolutePoseEstimator {
 public:
  // `capacity`: the largest number of correspondences Estimate() will see without allocating.
  AbsolutePoseEstimator(const PoseEstimationOptions& options, std::size_t capacity);

  // `observations`: the 2D points; `points`: their world points. Returns false (verdict lost)
  // when no pose with enough support exists. `inliers` (optional) receives one flag per
  // correspondence. `min_inlier_ratio` > 0 caps the hypotheses at those that find a pose with
  // that share of inliers (options().guided_min_inlier_ratio is the guided attempt's).
  bool Estimate(std::span<const BearingObservation> observations,
                std::span<const Eigen::Vector3d> points, PoseEstimate* estimate,
                std::vector<std::uint8_t>* inliers = nullptr, double min_inlier_ratio = 0);

  // Levenberg-Marquardt on the given correspondences from `pose` (all of them, Cauchy loss of
  // scale robust_scale_px). Exposed for tests and for refinement after guided re-matching.
  Rigid3 Refine(std::span<const BearingObservation> observations,
                std::span<const Eigen::Vector3d> points, Rigid3 pose, double robust_scale_px) const;

  const PoseEstimationOptions& options() const { return options_; }
  // Restarts RANSAC's random sequence (repeated estimates on the same correspondences).
  void Reseed(std::uint64_t seed) { rng_state_ = seed | 1; }

 private:
  PoseEstimationOptions options_;
  std::uint64_t rng_state_;
  std::vector<std::uint32_t> indices_;  // of the inliers being refined
};

}  // namespace sextant
