#include "sextant/evaluation/run_evaluation.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "sextant/core/error.h"
#include "sextant/testing/data.h"

namespace sextant {
namespace {

Rigid3 CameraAt(const Eigen::Vector3d& centre, double yaw_deg = 0) {
  Rigid3 world_from_cam;
  world_from_cam.rotation =
      Eigen::AngleAxisd(yaw_deg * std::numbers::pi / 180, Eigen::Vector3d::UnitY());
  world_from_cam.translation = centre;
  return world_from_cam.Inverse();
}

TEST(EvaluatePoseListTest, ErrorsOfThePosesWithATruthAndTheNamesOfTheOthers) {
  const std::map<std::string, Rigid3> truth{{"a.png", CameraAt({0, 0, 0})},
                                            {"b.png", CameraAt({1, 0, 0})}};
  const std::vector<PoseEntry> poses{{1, CameraAt({0, 0, 0.1}), 1, "a.png"},
                                     {2, CameraAt({1, 0, 0}, 2.0), 1, "b.png"},
                                     {3, CameraAt({5, 0, 0}), 1, "c.png"}};
  const PoseListErrors result = EvaluatePoseList(poses, truth, false);
  ASSERT_EQ(result.errors.size(), 2u);
  EXPECT_EQ(result.errors[0].name, "a.png");
  EXPECT_NEAR(result.errors[0].error.centre_m, 0.1, 1e-12);
  EXPECT_NEAR(result.errors[0].error.rotation_deg, 0, 1e-9);
  EXPECT_NEAR(result.errors[1].error.rotation_deg, 2.0, 1e-9);
  EXPECT_NEAR(result.errors[1].error.centre_m, 0, 1e-12);
  EXPECT_THAT(result.without_truth, ::testing::ElementsAre("c.png"));
  EXPECT_EQ(result.alignment.scale, 1);
}

TEST(EvaluatePoseListTest, AlignmentRemovesAScaledAndMovedFrame) {
  std::map<std::string, Rigid3> truth;
  std::vector<PoseEntry> poses;
  const Eigen::Vector3d centres[] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}};
  for (int i = 0; i < 5; ++i) {
    const std::string name = std::to_string(i) + ".png";
    truth[name] = CameraAt(centres[i], 10.0 * i);
    // The same cameras in a frame half as large, shifted by (3, 0, 0).
    poses.push_back({static_cast<std::uint32_t>(i + 1),
                     CameraAt(0.5 * centres[i] + Eigen::Vector3d(3, 0, 0), 10.0 * i), 1, name});
  }
  const PoseListErrors unaligned = EvaluatePoseList(poses, truth, false);
  EXPECT_GT(unaligned.errors[0].error.centre_m, 2.9);
  const PoseListErrors aligned = EvaluatePoseList(poses, truth, true);
  EXPECT_NEAR(aligned.alignment.scale, 2.0, 1e-9);
  for (const NamedPoseError& e : aligned.errors) {
    EXPECT_LT(e.error.centre_m, 1e-9) << e.name;
    EXPECT_LT(e.error.rotation_deg, 1e-6) << e.name;
  }
}

// A rig whose truth is another sensor's: the tracked camera sits 3 cm beside it, turned by 2
// degrees. A Sim(3) alignment leaves that offset in every error; the sensor offset removes it.
TEST(EvaluatePoseListTest, SensorOffsetRemovesAFixedPoseBetweenCameraAndTruthSensor) {
  Rigid3 offset;  // truth_from_estimated
  offset.rotation =
      Eigen::AngleAxisd(2.0 * std::numbers::pi / 180, Eigen::Vector3d(0.3, -1, 0.2).normalized());
  offset.translation = {0.03, -0.005, 0.01};
  Similarity3 estimate_from_truth;  // the estimate's world: scaled, turned and moved
  estimate_from_truth.scale = 0.2;
  estimate_from_truth.rotation = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized());
  estimate_from_truth.translation = {1, -2, 0.5};
  std::map<std::string, Rigid3> truth;
  std::vector<PoseEntry> poses;
  for (int i = 0; i < 40; ++i) {
    const double a = 0.15 * i;
    Rigid3 world_from_cam;  // a hand-held walk: turning, nodding, rolling a little
    world_from_cam.rotation = Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()) *
                              Eigen::AngleAxisd(0.3 * std::sin(1.3 * a), Eigen::Vector3d::UnitX()) *
                              Eigen::AngleAxisd(0.2 * std::cos(0.7 * a), Eigen::Vector3d::UnitZ());
    world_from_cam.translation = {std::cos(a), 0.1 * std::sin(2 * a), std::sin(a)};
    const std::string name = std::to_string(i) + ".png";
    truth[name] = world_from_cam.Inverse();
    // The tracked camera in the truth's world, then expressed in the estimate's.
    const Rigid3 estimate_in_truth_world = offset.Inverse() * truth[name];
    poses.push_back({static_cast<std::uint32_t>(i + 1),
                     estimate_from_truth.TransformPose(estimate_in_truth_world), 1, name});
  }
  const PoseListErrors sim3 = EvaluatePoseList(poses, truth, true);
  EXPECT_GT(sim3.errors[0].error.rotation_deg, 1.9);
  EXPECT_FALSE(sim3.sensor_offset);
  const PoseListErrors with_offset = EvaluatePoseList(poses, truth, true, true);
  ASSERT_TRUE(with_offset.sensor_offset);
  EXPECT_NEAR(with_offset.alignment.scale, 5.0, 1e-6);
  EXPECT_LT((with_offset.sensor_offset->translation - offset.translation).norm(), 1e-9)
      << with_offset.sensor_offset->translation.transpose();
  EXPECT_LT(with_offset.sensor_offset->rotation.angularDistance(offset.rotation), 1e-8);
  for (const NamedPoseError& e : with_offset.errors) {
    EXPECT_LT(e.error.centre_m, 1e-6) << e.name;
    EXPECT_LT(e.error.rotation_deg, 1e-5) << e.name;  // acos's precision near 0
  }
  // Without rotation the lever arm cannot be told from the worlds' translation: it stays 0.
  std::vector<PoseEntry> still;
  for (int i = 0; i < 5; ++i) {
    still.push_back({static_cast<std::uint32_t>(i + 1),
                     CameraAt(Eigen::Vector3d(i, i * i, 0.5 * i)), 1, std::to_string(i) + ".png"});
  }
  std::map<std::string, Rigid3> still_truth;
  for (const PoseEntry& p : still) still_truth[p.name] = p.cam_from_world;
  const PoseListErrors s = EvaluatePoseList(still, still_truth, true, true);
  EXPECT_LT(s.sensor_offset->translation.norm(), 1e-9);
}

TEST(SummarizeErrorsTest, MediansAndTheShareRegistered) {
  std::vector<NamedPoseError> errors(3);
  errors[0].error = {1.0, 0.01, 0.5};
  errors[1].error = {3.0, 0.03, 0.1};
  errors[2].error = {2.0, 0.02, 0.3};
  const ErrorSummary s = SummarizeErrors(errors, 4, 8);
  EXPECT_EQ(s.registered, 4u);
  EXPECT_DOUBLE_EQ(s.registration_rate, 0.5);
  EXPECT_DOUBLE_EQ(s.median_rotation_deg, 2.0);
  EXPECT_DOUBLE_EQ(s.median_translation_percent, 2.0);
  EXPECT_DOUBLE_EQ(s.median_centre_m, 0.3);
  const ErrorSummary none = SummarizeErrors({}, 0, 0);
  EXPECT_EQ(none.registration_rate, 0);
  EXPECT_TRUE(std::isnan(none.median_rotation_deg));
}

TEST(NamePosesByTimeTest, TheNearestTruthWithinTheWindowElseTheOwnTime) {
  const std::vector<TimedPose> truth{{1.00, {}}, {1.10, {}}, {1.20, {}}};
  const std::vector<std::string> names{"t1.00", "t1.10", "t1.20"};
  const std::vector<TimedPose> estimates{{1.005, {}}, {1.15, {}}, {1.21, {}}};
  const std::vector<PoseEntry> named = NamePosesByTime(estimates, truth, names, 0.02);
  ASSERT_EQ(named.size(), 3u);
  EXPECT_EQ(named[0].name, "t1.00");
  EXPECT_EQ(named[1].name, "t=1.150000");  // 50 ms from either neighbour
  EXPECT_EQ(named[2].name, "t1.20");
  EXPECT_EQ(named[2].id, 3u);
}

TEST(ReadFrameListTest, TumListsAndPlainImageLists) {
  testing::ScratchDir dir;
  auto read = [&](const std::string& name, const std::string& text) {
    testing::WriteText(dir / name, text);
    return ReadFrameList(dir / name);
  };
  const std::vector<FrameEntry> timed =
      read("rgb.txt", "# color images\n1.5 rgb/1.5.png\n\n1.6 rgb/1.6.png\n");
  const std::vector<FrameEntry> plain = read("list.txt", "images/a.png\nimages/b.png\n");
  ASSERT_EQ(timed.size(), 2u);
  ASSERT_EQ(plain.size(), 2u);
  EXPECT_TRUE(timed[0].has_time);
  EXPECT_FALSE(plain[0].has_time);
  EXPECT_DOUBLE_EQ(timed[1].time, 1.6);
  EXPECT_DOUBLE_EQ(plain[1].time, 1);  // the line's index
  EXPECT_EQ(timed[1].name, "1.6.png");
  EXPECT_EQ(plain[1].name, "b.png");
}

TEST(ReadFrameListTest, ABadTimestampNamesTheFileLine) {
  testing::ScratchDir dir;
  testing::WriteText(dir / "rgb.txt", "# header\n# header\n1.5 a.png\nsoon b.png\n");
  try {
    ReadFrameList(dir / "rgb.txt");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("rgb.txt:4:"));
    EXPECT_THAT(e.what(), ::testing::HasSubstr("'soon' is not a timestamp"));
  }
  EXPECT_THROW(ReadFrameList(dir / "missing.txt"), InputError);
}

}  // namespace
}  // namespace sextant
