#include "sextant/experiment/run_plots.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>

#include "sextant/core/error.h"
#include "sextant/testing/data.h"

namespace sextant {
namespace {

nlohmann::json ReadJson(const std::filesystem::path& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in) << path;
  return in ? nlohmann::json::parse(in) : nlohmann::json{};
}

// A run around a circle of radius 2 m in the plane y = 1.5, the estimate 1 cm off, with frames
// 5 and 6 lost.
std::vector<RunFrame> CircleRun(int count) {
  std::vector<RunFrame> frames;
  for (int i = 0; i < count; ++i) {
    const double angle = 2 * std::numbers::pi * i / count;
    RunFrame f;
    f.time = 0.1 * i;
    f.has_truth = true;
    f.true_centre = Eigen::Vector3d(2 * std::cos(angle), 1.5, 2 * std::sin(angle));
    f.posed = i != 5 && i != 6;
    if (f.posed) {
      f.estimated_centre = f.true_centre + Eigen::Vector3d(0.01, 0, 0);
      f.rotation_error_deg = 0.1 * i;
      f.centre_error_m = 0.01;
    }
    frames.push_back(f);
  }
  return frames;
}

TEST(RunPlotsTest, TheTrajectoryIsSeenInThePlaneOfTheTruth) {
  testing::ScratchDir dir;
  WriteRunPlots(CircleRun(40), "circle", "time (s)", dir / "plots");
  for (const char* chart : {"trajectory", "rotation_error", "centre_error"}) {
    for (const char* extension : {".png", ".svg", ".json"}) {
      EXPECT_TRUE(std::filesystem::exists(dir / "plots" / (std::string(chart) + extension)))
          << chart << extension;
    }
  }
  const nlohmann::json trajectory = ReadJson(dir / "plots" / "trajectory.json");
  ASSERT_EQ(trajectory.at("series").size(), 3u);
  const nlohmann::json& truth = trajectory.at("series").at(0);
  EXPECT_EQ(truth.at("name"), "truth");
  // The circle's plane is the view: every truth point lies 2 m from the centre in it.
  for (std::size_t i = 0; i < truth.at("values").size(); ++i) {
    const double u = truth.at("x").at(i), v = truth.at("values").at(i);
    EXPECT_NEAR(std::hypot(u, v), 2.0, 1e-9) << i;
  }
  const nlohmann::json& estimate = trajectory.at("series").at(1);
  EXPECT_TRUE(estimate.at("values").at(5).is_null()) << "the estimate breaks where it was lost";
  EXPECT_FALSE(estimate.at("values").at(4).is_null());
  EXPECT_EQ(trajectory.at("series").at(2).at("name"), "lost (2 of 40 frames)");
}

TEST(RunPlotsTest, ErrorsOverTimeLeaveGapsAtTheLostFrames) {
  testing::ScratchDir dir;
  WriteRunPlots(CircleRun(20), "circle", "time (s)", dir.path());
  const nlohmann::json rotation = ReadJson(dir / "rotation_error.json");
  EXPECT_EQ(rotation.at("x_label"), "time (s)");
  const nlohmann::json& values = rotation.at("series").at(0).at("values");
  ASSERT_EQ(values.size(), 20u);
  EXPECT_DOUBLE_EQ(values.at(3).get<double>(), 0.3);
  EXPECT_TRUE(values.at(6).is_null());
  EXPECT_DOUBLE_EQ(rotation.at("series").at(0).at("x").at(19).get<double>(), 1.9);
}

TEST(TrackingGapTest, TheLongestStretchWithoutAPose) {
  std::vector<RunFrame> frames = CircleRun(20);  // 0.1 s apart, frames 5 and 6 lost
  TrackingGap gap = LongestTrackingGap(frames);
  EXPECT_NEAR(gap.seconds, 0.3, 1e-9);  // from frame 4 to frame 7
  EXPECT_NEAR(gap.from, 0.4, 1e-9);
  EXPECT_EQ(gap.lost, 2u);
  // Lost at the start and at the end: counted from the first frame, to the last.
  for (int i : {0, 1, 2, 3}) frames[static_cast<std::size_t>(i)].posed = false;
  gap = LongestTrackingGap(frames);
  EXPECT_NEAR(gap.seconds, 0.4, 1e-9);
  EXPECT_EQ(gap.lost, 4u);
  for (int i = 14; i < 20; ++i) frames[static_cast<std::size_t>(i)].posed = false;
  gap = LongestTrackingGap(frames);
  EXPECT_NEAR(gap.seconds, 0.6, 1e-9);  // frame 13 to 19
  EXPECT_NEAR(gap.to, 1.9, 1e-9);
  EXPECT_EQ(gap.lost, 6u);
  // Every frame posed: the frame period. None: the whole run.
  for (RunFrame& f : frames) f.posed = true;
  EXPECT_NEAR(LongestTrackingGap(frames).seconds, 0.1, 1e-9);
  EXPECT_EQ(LongestTrackingGap(frames).lost, 0u);
  for (RunFrame& f : frames) f.posed = false;
  EXPECT_NEAR(LongestTrackingGap(frames).seconds, 1.9, 1e-9);
  EXPECT_EQ(LongestTrackingGap(frames).lost, 20u);
  EXPECT_EQ(LongestTrackingGap({}).seconds, 0);
}

TEST(RunPlotsTest, ARunWithoutTruthIsAnErrorAndWritesNothing) {
  testing::ScratchDir dir;
  std::vector<RunFrame> frames = CircleRun(10);
  for (RunFrame& f : frames) f.has_truth = false;
  EXPECT_THROW(WriteRunPlots(frames, "none", "time (s)", dir / "plots"), InputError);
  EXPECT_FALSE(std::filesystem::exists(dir / "plots"));
}

}  // namespace
}  // namespace sextant
