#include "sextant/localize/world_pose.h"

#include <gtest/gtest.h>

#include <random>

namespace sextant {
namespace {

// The first-order propagation against the empirical covariance of perturbed poses.
TEST(WorldPoseCovariance, MatchesMonteCarlo) {
  const Rigid3 cam_from_world{
      Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized())),
      Eigen::Vector3d(0.5, -1.2, 3.0)};
  Eigen::Matrix<double, 6, 6> a = Eigen::Matrix<double, 6, 6>::Random();
  const Matrix6d covariance = 1e-6 * (a * a.transpose() + Matrix6d::Identity());
  const Eigen::LLT<Matrix6d> llt(covariance);
  const Matrix6d l = llt.matrixL();
  std::mt19937 random(3);
  std::normal_distribution<double> normal;
  const Rigid3 world_from_cam = cam_from_world.Inverse();
  constexpr int kSamples = 200000;
  Matrix6d empirical = Matrix6d::Zero();
  for (int s = 0; s < kSamples; ++s) {
    Eigen::Matrix<double, 6, 1> z;
    for (int i = 0; i < 6; ++i) z[i] = normal(random);
    const Eigen::Matrix<double, 6, 1> d = l * z;
    const Eigen::Vector3d w = d.head<3>();
    Rigid3 perturbed = cam_from_world;
    perturbed.rotation =
        Eigen::Quaterniond(Eigen::AngleAxisd(w.norm(), w.normalized())) * cam_from_world.rotation;
    perturbed.translation += d.tail<3>();
    const Rigid3 world = perturbed.Inverse();
    Eigen::Matrix<double, 6, 1> e;
    e.head<3>() = world.translation - world_from_cam.translation;
    const Eigen::AngleAxisd r(world.rotation * world_from_cam.rotation.conjugate());
    e.tail<3>() = r.angle() * r.axis();
    empirical += e * e.transpose();
  }
  empirical /= kSamples;
  const Matrix6d predicted = WorldPoseCovariance(cam_from_world, covariance);
  EXPECT_LT((empirical - predicted).norm(), 0.02 * predicted.norm()) << "predicted\n"
                                                                     << predicted << "\nempirical\n"
                                                                     << empirical;
}

}  // namespace
}  // namespace sextant
