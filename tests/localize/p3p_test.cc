#include "sextant/localize/p3p.h"

#include <gtest/gtest.h>

#include <random>

namespace sextant {
namespace {

Rigid3 RandomPose(std::mt19937& rng) {
  std::normal_distribution<double> n(0, 1);
  return {Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized(),
          {n(rng), n(rng), n(rng) + 5}};
}

TEST(P3PTest, RecoversRandomPosesExactly) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  int recovered = 0;
  constexpr int kTrials = 200;
  for (int trial = 0; trial < kTrials; ++trial) {
    const Rigid3 truth = RandomPose(rng);
    std::array<Eigen::Vector3d, 3> points, bearings;
    for (int i = 0; i < 3; ++i) {
      // Points in front of the camera, then expressed in the world.
      const Eigen::Vector3d in_cam(u(rng), u(rng), 4 + u(rng));
      points[i] = truth.Inverse() * in_cam;
      bearings[i] = in_cam.normalized();
    }
    std::array<Rigid3, 4> poses;
    const int n = SolveP3P(bearings, points, &poses);
    double best = 1e9;
    for (int k = 0; k < n; ++k) {
      best = std::min(best, poses[k].rotation.angularDistance(truth.rotation) +
                                (poses[k].translation - truth.translation).norm());
    }
    recovered += best < 1e-6;
  }
  EXPECT_GE(recovered, kTrials - 2);  // near-degenerate draws may lose precision
}

TEST(P3PTest, DegenerateInputGivesNoPose) {
  std::array<Eigen::Vector3d, 3> points = {Eigen::Vector3d(0, 0, 5), Eigen::Vector3d(1, 0, 5),
                                           Eigen::Vector3d(2, 0, 5)};
  std::array<Eigen::Vector3d, 3> bearings;
  for (int i = 0; i < 3; ++i) bearings[i] = points[i].normalized();
  std::array<Rigid3, 4> poses;
  EXPECT_EQ(SolveP3P(bearings, points, &poses), 0);
}

}  // namespace
}  // namespace sextant
