#include "sextant/core/alignment.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstddef>

#include "sextant/core/error.h"

namespace sextant {

Similarity3 AlignCentres(const std::vector<Eigen::Vector3d>& estimated,
                         const std::vector<Eigen::Vector3d>& truth) {
  if (estimated.size() != truth.size() || estimated.size() < 3) {
    throw InputError("Sim(3) alignment needs 3 or more registered images with ground truth");
  }
  Eigen::Matrix3Xd from(3, estimated.size()), to(3, truth.size());
  for (std::size_t i = 0; i < estimated.size(); ++i) {
    from.col(static_cast<Eigen::Index>(i)) = estimated[i];
    to.col(static_cast<Eigen::Index>(i)) = truth[i];
  }
  const Eigen::Matrix4d T = Eigen::umeyama(from, to, true);
  Similarity3 s;
  const Eigen::Matrix3d sR = T.topLeftCorner<3, 3>();
  s.scale = std::cbrt(sR.determinant());
  if (!(s.scale > 0) || !std::isfinite(s.scale)) {
    throw InputError("Sim(3) alignment failed: the camera centres are degenerate");
  }
  s.rotation = Eigen::Quaterniond(sR / s.scale).normalized();
  s.translation = T.topRightCorner<3, 1>();
  return s;
}

namespace {

// The mean of rotations that differ by noise: quaternions put on one hemisphere, averaged and
// normalised.
Eigen::Quaterniond MeanRotation(const std::vector<Eigen::Quaterniond>& rotations) {
  Eigen::Vector4d sum = Eigen::Vector4d::Zero();
  for (std::size_t i = 0; i < rotations.size(); ++i) {
    Eigen::Vector4d q = rotations[i].normalized().coeffs();
    if (i > 0 && q.dot(sum) < 0) q = -q;
    sum += q;
  }
  return Eigen::Quaterniond(sum).normalized();
}

}  // namespace

Similarity3 AlignPoses(const std::vector<Rigid3>& estimated_cam_from_world,
                       const std::vector<Rigid3>& truth_cam_from_world) {
  const std::size_t n = estimated_cam_from_world.size();
  std::vector<Eigen::Vector3d> estimated(n), truth(n);
  for (std::size_t i = 0; i < n; ++i) {
    estimated[i] = estimated_cam_from_world[i].Centre();
    truth[i] = truth_cam_from_world[i].Centre();
  }
  Similarity3 sim = AlignCentres(estimated, truth);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& c : truth) mean += c;
  mean /= static_cast<double>(n);
  double spread = 0, centre_residual = 0;
  for (std::size_t i = 0; i < n; ++i) {
    spread += (truth[i] - mean).squaredNorm();
    centre_residual += (sim * estimated[i] - truth[i]).squaredNorm();
  }
  spread = std::max(std::sqrt(spread / static_cast<double>(n)), 1e-9);
  centre_residual = std::sqrt(centre_residual / static_cast<double>(n));
  // Each frame alone gives the worlds' rotation as truth_R^T estimated_R; their scatter about
  // the mean says how far the orientations can be trusted.
  std::vector<Eigen::Quaterniond> per_frame(n);
  for (std::size_t i = 0; i < n; ++i) {
    per_frame[i] =
        truth_cam_from_world[i].rotation.conjugate() * estimated_cam_from_world[i].rotation;
  }
  const Eigen::Quaterniond mean_quaternion = MeanRotation(per_frame);
  double orientation_scatter = 0;
  for (const Eigen::Quaterniond& q : per_frame) {
    orientation_scatter += std::pow(q.angularDistance(mean_quaternion), 2);
  }
  orientation_scatter = std::sqrt(orientation_scatter / static_cast<double>(n));
  // The arm (axis points that far from each centre) weighs the orientations against the
  // centres by their precision: an orientation off by theta moves its points by arm * theta, so
  // arm = centre residual / orientation scatter gives each its inverse-variance weight. Over a
  // short path the centres fix the rotation poorly while a model's orientations agree with the
  // truth's to a few thousandths of a degree; kept within 0.1 to 100 times the path's spread.
  const double arm = std::clamp(centre_residual / std::max(orientation_scatter, 1e-12),
                                0.1 * spread, 100 * spread);
  for (int pass = 0; pass < 2; ++pass) {  // the estimate's arm needs the scale: refine it once
    std::vector<Eigen::Vector3d> from = estimated, to = truth;
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Matrix3d world_from_estimated =
          estimated_cam_from_world[i].rotation.conjugate().toRotationMatrix();
      const Eigen::Matrix3d world_from_true =
          truth_cam_from_world[i].rotation.conjugate().toRotationMatrix();
      for (int axis = 0; axis < 3; ++axis) {
        from.push_back(estimated[i] + arm / sim.scale * world_from_estimated.col(axis));
        to.push_back(truth[i] + arm * world_from_true.col(axis));
      }
    }
    sim = AlignCentres(from, to);
  }
  return sim;
}

SensorOffsetAlignment AlignWithSensorOffset(const std::vector<Rigid3>& estimated_cam_from_world,
                                            const std::vector<Rigid3>& truth_cam_from_world) {
  const std::size_t n = estimated_cam_from_world.size();
  if (truth_cam_from_world.size() != n) {
    throw InputError("sensor offset alignment: as many truths as estimates needed");
  }
  std::vector<Eigen::Vector3d> estimated_centres(n), true_centres(n), targets(n);
  for (std::size_t i = 0; i < n; ++i) {
    estimated_centres[i] = estimated_cam_from_world[i].Centre();
    true_centres[i] = truth_cam_from_world[i].Centre();
  }
  // With truth = offset * estimate (offset = [R | t]), the estimate's centre is the truth's
  // moved by the lever arm: c_est = c_true + R_true^T t.
  SensorOffsetAlignment a;
  Eigen::Vector3d lever = Eigen::Vector3d::Zero();  // t
  // The worlds' translation and the lever arm are solved together (linear least squares), so
  // that the part of the lever arm a translation explains is not traded back and forth slowly:
  // residual s R c_est + t - R_true^T lever - c_true. Its normal matrix depends on the true
  // rotations alone.
  std::vector<Eigen::Matrix<double, 3, 6>> jacobians(n);
  Eigen::Matrix<double, 6, 6> normal = Eigen::Matrix<double, 6, 6>::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    jacobians[i].leftCols<3>().setIdentity();
    jacobians[i].rightCols<3>() = -truth_cam_from_world[i].rotation.conjugate().toRotationMatrix();
    normal += jacobians[i].transpose() * jacobians[i];
  }
  // The lever arm's information once the translation is free (Schur complement): zero when
  // the rotations do not vary, and then there is no lever arm to find.
  const Eigen::Matrix3d lever_information =
      normal.bottomRightCorner<3, 3>() - normal.bottomLeftCorner<3, 3>() *
                                             normal.topLeftCorner<3, 3>().inverse() *
                                             normal.topRightCorner<3, 3>();
  const bool lever_observable =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(lever_information).eigenvalues()(0) >=
      1e-3 * static_cast<double>(n);
  const auto solver = normal.ldlt();
  constexpr int kMaxIterations = 200;
  for (a.iterations = 1; lever_observable && a.iterations <= kMaxIterations; ++a.iterations) {
    for (std::size_t i = 0; i < n; ++i) {
      targets[i] = true_centres[i] + truth_cam_from_world[i].rotation.conjugate() * lever;
    }
    a.world = AlignCentres(estimated_centres, targets);
    Eigen::Matrix<double, 6, 1> rhs = Eigen::Matrix<double, 6, 1>::Zero();
    for (std::size_t i = 0; i < n; ++i) {
      rhs -= jacobians[i].transpose() *
             (a.world.scale * (a.world.rotation * estimated_centres[i]) - true_centres[i]);
    }
    const Eigen::Vector3d next = solver.solve(rhs).tail<3>();
    const bool settled = (next - lever).norm() <= 1e-13 * (1 + next.norm());
    lever = next;
    if (settled) break;
  }
  for (std::size_t i = 0; i < n; ++i) {
    targets[i] = true_centres[i] + truth_cam_from_world[i].rotation.conjugate() * lever;
  }
  a.world = AlignCentres(estimated_centres, targets);
  std::vector<Eigen::Quaterniond> offsets(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Quaterniond estimated_in_truth =
        a.world.TransformPose(estimated_cam_from_world[i]).rotation;
    offsets[i] = truth_cam_from_world[i].rotation * estimated_in_truth.conjugate();
  }
  a.truth_from_estimated.rotation = MeanRotation(offsets);
  a.truth_from_estimated.translation = lever;
  return a;
}

}  // namespace sextant
