#include "sextant/evaluation/evaluate_run.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

#include "sextant/core/error.h"
#include "sextant/testing/data.h"
#include "sextant/testing/errors.h"

namespace sextant {
namespace {

Rigid3 CameraAt(double x) {
  Rigid3 world_from_cam;
  world_from_cam.translation = {x, 0.1 * x * x, 1};
  return world_from_cam.Inverse();
}

std::string ErrorOfRun(const RunEvaluationOptions& o) {
  return testing::InputErrorOf([&] { EvaluateRun(o); });
}

class EvaluateRunTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::vector<PosedCamera> truth;
    std::vector<TimedPose> timed;
    for (int i = 0; i < 4; ++i) {
      truth.push_back({std::to_string(i) + ".png", {}, CameraAt(i)});
      truth.back().camera = {CameraModel::kPinhole, 640, 480, 500, 500, 320, 240};
      timed.push_back({1.0 + 0.1 * i, CameraAt(i)});
    }
    WritePosedCameras(truth, dir_ / "cameras_w2c.txt");
    WriteTumTrajectory(timed, dir_ / "groundtruth.txt");
    // Three of the four images posed, one of them 0.1 m off; and the same by time.
    WritePoseList({{1, CameraAt(0), 1, "0.png"},
                   {2, CameraAt(1.1), 1, "1.png"},
                   {3, CameraAt(3), 1, "3.png"}},
                  dir_ / "poses.txt");
    WriteTumTrajectory({{1.0, CameraAt(0)}, {1.1, CameraAt(1.1)}, {1.3, CameraAt(3)}},
                       dir_ / "poses_tum.txt");
  }
  testing::ScratchDir dir_;
};

TEST_F(EvaluateRunTest, ByNameCountsTheTruthsImages) {
  RunEvaluationOptions o;
  o.poses = dir_ / "poses.txt";
  o.truth = dir_ / "cameras_w2c.txt";
  o.baseline = dir_ / "poses.txt";
  const RunEvaluation run = EvaluateRun(o);
  EXPECT_FALSE(run.timed);
  EXPECT_TRUE(run.frames_known);
  EXPECT_EQ(run.queried, 4u);
  ASSERT_EQ(run.ours.errors.errors.size(), 3u);
  EXPECT_NEAR(run.ours.errors.errors[1].error.centre_m, std::hypot(0.1, 0.1 * (1.21 - 1)), 1e-9);
  EXPECT_DOUBLE_EQ(run.ours.summary.registration_rate, 0.75);
  ASSERT_TRUE(run.baseline);
  EXPECT_EQ(run.baseline->poses.size(), 3u);
  const std::vector<FrameEntry> frames = RunFrameList(run);  // the poses, in order
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[2].name, "3.png");
  EXPECT_FALSE(frames[2].has_time);
}

TEST_F(EvaluateRunTest, ByTimeNamesThePosesByTheTruthAndCountsFramesGiven) {
  RunEvaluationOptions o;
  o.poses = dir_ / "poses_tum.txt";
  o.truth = dir_ / "groundtruth.txt";
  RunEvaluation run = EvaluateRun(o);
  EXPECT_TRUE(run.timed);
  EXPECT_FALSE(run.frames_known);  // a trajectory's entries are not the frames
  EXPECT_EQ(run.queried, 3u);
  EXPECT_EQ(run.ours.poses[1].name, "1.100000");
  EXPECT_THAT(run.ours.times, ::testing::ElementsAre(1.0, 1.1, 1.3));
  EXPECT_TRUE(run.ours.errors.without_truth.empty());
  testing::WriteText(dir_ / "rgb.txt", "1.0 a.png\n1.1 b.png\n1.2 c.png\n1.3 d.png\n1.4 e.png\n");
  o.frames = dir_ / "rgb.txt";
  run = EvaluateRun(o);
  EXPECT_TRUE(run.frames_known);
  EXPECT_EQ(run.queried, 5u);
  EXPECT_DOUBLE_EQ(run.ours.summary.registration_rate, 0.6);
}

TEST_F(EvaluateRunTest, TheLocateReportCountsWhatWasQueried) {
  RunEvaluationOptions o;
  o.poses = dir_ / "poses.txt";
  o.truth = dir_ / "cameras_w2c.txt";
  testing::WriteText(dir_ / "locate.json", R"({"images": [{}, {}, {}, {}, {}, {}]})");
  o.report = dir_ / "locate.json";
  EXPECT_EQ(EvaluateRun(o).queried, 6u);
  testing::WriteText(dir_ / "other.json", R"({"frames": 3})");
  o.report = dir_ / "other.json";
  EXPECT_THAT(ErrorOfRun(o), ::testing::HasSubstr("other.json: not a locate report"));
  o.report = dir_ / "missing.json";
  EXPECT_THAT(ErrorOfRun(o), ::testing::HasSubstr("missing.json: cannot open report"));
}

TEST_F(EvaluateRunTest, AnEmptyRunTrackedNothingAndMixedFormsAreRefused) {
  testing::WriteText(dir_ / "empty.txt", "# nothing\n");
  RunEvaluationOptions o;
  o.poses = dir_ / "empty.txt";
  o.truth = dir_ / "groundtruth.txt";
  const RunEvaluation run = EvaluateRun(o);
  EXPECT_TRUE(run.ours.poses.empty());
  EXPECT_EQ(run.ours.summary.registered, 0u);
  o.poses = dir_ / "poses.txt";  // images.txt lines against a trajectory
  EXPECT_THAT(ErrorOfRun(o), ::testing::HasSubstr("poses.txt: the truth is a TUM trajectory"));
  o.truth.clear();
  EXPECT_THAT(ErrorOfRun(o), ::testing::HasSubstr("no ground truth"));
  o.truth = dir_ / "cameras_w2c.txt";
  o.sensor_offset = true;
  EXPECT_THAT(ErrorOfRun(o), ::testing::HasSubstr("sensor_offset needs align"));
}

}  // namespace
}  // namespace sextant
