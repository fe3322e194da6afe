#include "sextant/core/alignment.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "sextant/core/error.h"
#include "sextant/testing/errors.h"

namespace sextant {
namespace {

// A straight path: the centres alone say nothing of the rotation about it; the orientations do.
TEST(AlignPosesTest, RecoversTheSimilarityOnAStraightPath) {
  Similarity3 truth_from_estimate;
  truth_from_estimate.scale = 3;
  truth_from_estimate.rotation = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, -1, 2).normalized());
  truth_from_estimate.translation = {0.5, 2, -1};
  std::vector<Rigid3> estimated, truth;
  for (int i = 0; i < 8; ++i) {
    Rigid3 world_from_cam;
    world_from_cam.rotation = Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d::UnitY());
    world_from_cam.translation = {0.2 * i, 0, 0};
    estimated.push_back(world_from_cam.Inverse());
    truth.push_back(truth_from_estimate.TransformPose(estimated.back()));
  }
  const Similarity3 sim = AlignPoses(estimated, truth);
  EXPECT_NEAR(sim.scale, 3, 1e-9);
  EXPECT_LT(sim.rotation.angularDistance(truth_from_estimate.rotation), 1e-9);
  EXPECT_LT((sim.translation - truth_from_estimate.translation).norm(), 1e-9);
}

// A short path whose centres are known to 1 % of its size and whose orientations are exact (a
// model's are, to a few thousandths of a degree): the orientations must decide the rotation.
// With both weighed alike, as before, the centres' noise turned it by tenths of a degree.
TEST(AlignPosesTest, WeighsExactOrientationsAboveNoisyCentres) {
  Similarity3 truth_from_estimate;
  truth_from_estimate.scale = 0.05;
  truth_from_estimate.rotation = Eigen::AngleAxisd(2.0, Eigen::Vector3d(0, 1, 1).normalized());
  truth_from_estimate.translation = {1, 0, 0.5};
  std::vector<Rigid3> estimated, truth;
  for (int i = 0; i < 30; ++i) {
    Rigid3 world_from_cam;
    world_from_cam.rotation = Eigen::AngleAxisd(0.02 * i, Eigen::Vector3d::UnitY()) *
                              Eigen::AngleAxisd(0.01 * i, Eigen::Vector3d::UnitX());
    world_from_cam.translation = {0.1 * i, 0.02 * std::sin(i), 0.01 * i};
    estimated.push_back(world_from_cam.Inverse());
    Rigid3 true_pose = truth_from_estimate.TransformPose(estimated.back());
    // Centre noise of about 1 % of the path (3 m in the estimate's units, 0.15 in the truth's).
    const Eigen::Vector3d noise(0.0015 * std::cos(3.7 * i), 0.0015 * std::sin(5.3 * i),
                                0.0015 * std::cos(1.9 * i + 1));
    true_pose.translation -= true_pose.rotation * noise;
    truth.push_back(true_pose);
  }
  const Similarity3 sim = AlignPoses(estimated, truth);
  EXPECT_LT(sim.rotation.angularDistance(truth_from_estimate.rotation) * 180 / M_PI, 0.005);
  EXPECT_NEAR(sim.scale, 0.05, 0.001);
}

TEST(AlignCentresTest, RecoversAScaledTurnedAndMovedSet) {
  Similarity3 truth_from_estimate;
  truth_from_estimate.scale = 0.25;
  truth_from_estimate.rotation = Eigen::AngleAxisd(-1.2, Eigen::Vector3d(0, 1, 1).normalized());
  truth_from_estimate.translation = {-3, 0, 7};
  const std::vector<Eigen::Vector3d> estimated{{0, 0, 0}, {1, 0, 0}, {0, 2, 0}, {0, 0, 3}};
  std::vector<Eigen::Vector3d> truth;
  for (const Eigen::Vector3d& c : estimated) truth.push_back(truth_from_estimate * c);
  const Similarity3 sim = AlignCentres(estimated, truth);
  EXPECT_NEAR(sim.scale, 0.25, 1e-12);
  EXPECT_LT(sim.rotation.angularDistance(truth_from_estimate.rotation), 1e-9);
  EXPECT_LT((sim.translation - truth_from_estimate.translation).norm(), 1e-9);
}

// Too few centres, lists of different lengths, or all centres in one place: an InputError that
// says why, never a similarity made of NaNs.
TEST(AlignCentresTest, TooFewOrDegenerateCentresAreAnInputError) {
  const std::vector<Eigen::Vector3d> two{{0, 0, 0}, {1, 0, 0}};
  const std::vector<Eigen::Vector3d> three{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  const std::vector<Eigen::Vector3d> same(4, Eigen::Vector3d(1, 2, 3));
  auto message = [](const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) {
    return testing::InputErrorOf([&] { AlignCentres(a, b); });
  };
  EXPECT_THAT(message(two, two), ::testing::HasSubstr("needs 3 or more"));
  EXPECT_THAT(message(three, two), ::testing::HasSubstr("needs 3 or more"));
  EXPECT_THAT(message(same, three), ::testing::HasSubstr("needs 3 or more"));
  EXPECT_THAT(message(same, same), ::testing::HasSubstr("degenerate"));
  EXPECT_THROW(AlignPoses(std::vector<Rigid3>(2), std::vector<Rigid3>(2)), InputError);
}

}  // namespace
}  // namespace sextant
