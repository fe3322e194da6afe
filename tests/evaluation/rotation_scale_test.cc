#include "sextant/evaluation/rotation_scale.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <random>
#include <vector>

namespace sextant {
namespace {

Eigen::Quaterniond Exp(const Eigen::Vector3d& w) {
  return w.norm() > 0 ? Eigen::Quaterniond(Eigen::AngleAxisd(w.norm(), w.normalized()))
                      : Eigen::Quaterniond::Identity();
}

// A hand-held camera's turns, a degree or two a step; the estimate sees each step's pan and tilt
// scaled by `pan_tilt` and its roll by `roll`.
void Trajectories(double pan_tilt, double roll, std::vector<Rigid3>* truth,
                  std::vector<Rigid3>* estimated) {
  std::mt19937 random(7);
  std::normal_distribution<double> step(0, 0.03);
  Rigid3 t, e;
  for (int k = 0; k < 200; ++k) {
    truth->push_back(t);
    estimated->push_back(e);
    const Eigen::Vector3d w(step(random), step(random), step(random));
    // cam_k_from_cam_k+1 = Exp(w), so cam_k+1_from_world = Exp(w)^T cam_k_from_world.
    t.rotation = (Exp(w).conjugate() * t.rotation).normalized();
    const Eigen::Vector3d w_seen(pan_tilt * w.x(), pan_tilt * w.y(), roll * w.z());
    e.rotation = (Exp(w_seen).conjugate() * e.rotation).normalized();
  }
}

TEST(RotationScale, IsOneForTheTruthItself) {
  std::vector<Rigid3> truth, estimated;
  Trajectories(1, 1, &truth, &estimated);
  const RotationScale scale = MeasureRotationScale(estimated, truth);
  EXPECT_NEAR(scale.pan_tilt, 1, 1e-9);
  EXPECT_NEAR(scale.roll, 1, 1e-9);
  EXPECT_EQ(scale.pairs, 199u + 198u + 197u);
}

TEST(RotationScale, TellsAFocalLengthErrorFromRoll) {
  std::vector<Rigid3> truth, estimated;
  Trajectories(0.9, 1, &truth, &estimated);
  const RotationScale single = MeasureRotationScale(estimated, truth, 1);
  EXPECT_NEAR(single.pan_tilt, 0.9, 1e-9);
  EXPECT_NEAR(single.roll, 1, 1e-9);
  // Over three steps the turns compose, and no longer scale exactly.
  const RotationScale three = MeasureRotationScale(estimated, truth);
  EXPECT_NEAR(three.pan_tilt, 0.9, 0.01);
  EXPECT_NEAR(three.roll, 1, 0.01);
}

TEST(RotationScale, DoesNotDependOnTheWorldFrame) {
  std::vector<Rigid3> truth, estimated;
  Trajectories(1.05, 0.97, &truth, &estimated);
  const Eigen::Quaterniond world_turn(
      Eigen::AngleAxisd(1.1, Eigen::Vector3d(1, 2, 3).normalized()));
  std::vector<Rigid3> moved = estimated;
  for (Rigid3& pose : moved) pose.rotation = pose.rotation * world_turn;
  const RotationScale a = MeasureRotationScale(estimated, truth);
  const RotationScale b = MeasureRotationScale(moved, truth);
  EXPECT_NEAR(a.pan_tilt, b.pan_tilt, 1e-9);
  EXPECT_NEAR(a.roll, b.roll, 1e-9);
  EXPECT_NEAR(a.pan_tilt, 1.05, 0.01);
}

TEST(RotationScale, StandingStillSaysNothing) {
  const std::vector<Rigid3> still(10);
  const RotationScale scale = MeasureRotationScale(still, still);
  EXPECT_FALSE(scale.Measured());
  EXPECT_EQ(scale.pan_tilt, 1);
}

}  // namespace
}  // namespace sextant
