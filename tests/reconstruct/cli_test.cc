// `sextant map reconstruct` with the real COLMAP on the desk scene's video (20 of its 60
// frames), aligned to the ground truth, then `sextant map build` on the result.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "sextant/sfm/colmap.h"
#include "sextant/testing/build_paths.h"
#include "sextant/testing/run_command.h"

namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;

using sextant::testing::CommandResult;

CommandResult Sextant(const std::string& args) {
  return sextant::testing::RunCommand((sextant::testing::BinaryDir() / "tools/sextant").string() +
                                      " " + args);
}

fs::path Scene() {
  return (sextant::testing::BinaryDir() / SEXTANT_TEST_SCENE_FROM_BINARY / "desk")
      .lexically_normal();
}

// The true camera centres by image name, from cameras_w2c.txt (world_from_cam inverted).
std::map<std::string, Eigen::Vector3d> TrueCentres() {
  std::ifstream in(Scene() / "video" / "cameras_w2c.txt");
  std::map<std::string, Eigen::Vector3d> centres;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    std::string name;
    double w, h, fx, fy, cx, cy, skew, qw, qx, qy, qz, tx, ty, tz;
    s >> name >> w >> h >> fx >> fy >> cx >> cy >> skew >> qw >> qx >> qy >> qz >> tx >> ty >> tz;
    sextant::Rigid3 cam_from_world{Eigen::Quaterniond(qw, qx, qy, qz).normalized(), {tx, ty, tz}};
    centres[name] = cam_from_world.Centre();
  }
  return centres;
}

class Work : public ::testing::Test {
 protected:
  void SetUp() override {
    work_ = fs::temp_directory_path() / ("reconstruct_cli_" + std::to_string(::getpid()));
    fs::remove_all(work_);
  }
  void TearDown() override { fs::remove_all(work_); }
  fs::path work_;
};

TEST_F(Work, DeskVideoToAlignedModelAndMap) {
  const fs::path video = Scene() / "video";
  ASSERT_TRUE(fs::exists(video / "rgb.txt")) << "the daemon/scene fixture makes " << video;
  const std::string reconstruct =
      "map reconstruct --input " + (video / "rgb.txt").string() + " --work " + work_.string() +
      " --every 3 --overlap 5 --intrinsics 525,525,319.5,239.5 --scale-from " +
      (video / "groundtruth.txt").string() + " --no-progress";
  const CommandResult run = Sextant(reconstruct);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_THAT(run.output, HasSubstr("aligned by poses"));

  std::ifstream in(work_ / "report.json");
  const nlohmann::json report = nlohmann::json::parse(in);
  EXPECT_EQ(report["frames"]["given"], 20);
  EXPECT_GE(report["registered"].get<int>(), 18) << report.dump(2);
  EXPECT_LT(report["reprojection_mean_px"].get<double>(), 1.0);
  EXPECT_GT(report["points"].get<int>(), 1000);
  EXPECT_LT(report["frame"]["rms_residual_m"].get<double>(), 0.01);
  // The orientations are aligned too (measured 0.019 deg RMS).
  EXPECT_LT(report["frame"]["rms_residual_deg"].get<double>(), 0.5);
  // With the true focal length the model turns as the truth does, about every axis.
  EXPECT_GT(report["frame"]["turn_pairs"].get<int>(), 30);
  EXPECT_NEAR(report["frame"]["pan_tilt_scale"].get<double>(), 1, 0.02);
  EXPECT_NEAR(report["frame"]["roll_scale"].get<double>(), 1, 0.05);
  EXPECT_THAT(run.output, HasSubstr("turns: "));
  EXPECT_THAT(run.output, Not(HasSubstr("one of the two focal lengths is off")));

  // Checked here independently of the alignment's own residuals: every registered camera
  // centre within 2 cm of the truth, in the truth's frame (metres).
  const sextant::Reconstruction model = sextant::ReadColmap(work_ / "model");
  const std::map<std::string, Eigen::Vector3d> truth = TrueCentres();
  for (const auto& [id, image] : model.images) {
    ASSERT_TRUE(truth.contains(image.name)) << image.name;
    EXPECT_LT((image.cam_from_world.Centre() - truth.at(image.name)).norm(), 0.02) << image.name;
  }

  // The same command again resumes: every COLMAP stage is skipped. With --map it also builds
  // the map, as `map build` does with its defaults.
  const fs::path resumed_map = work_ / "resumed.smap";
  const CommandResult again = Sextant(reconstruct + " --map " + resumed_map.string());
  ASSERT_EQ(again.exit_code, 0) << again.output;
  EXPECT_THAT(again.output, HasSubstr("mapper: done before"));
  EXPECT_THAT(again.output, HasSubstr("map: " + resumed_map.string()));

  const fs::path map = work_ / "desk.smap";
  const CommandResult build =
      Sextant("map build --sfm " + (work_ / "model").string() + " --images " +
              (work_ / "images").string() + " --out " + map.string() + " --no-progress");
  ASSERT_EQ(build.exit_code, 0) << build.output;
  const CommandResult info = Sextant("map info --json " + map.string());
  ASSERT_EQ(info.exit_code, 0) << info.output;
  const nlohmann::json map_info = nlohmann::json::parse(info.output.substr(info.output.find('{')));
  EXPECT_GT(map_info["keypoints"].get<int>(), 200) << info.output;
  const CommandResult resumed_info = Sextant("map info --json " + resumed_map.string());
  ASSERT_EQ(resumed_info.exit_code, 0) << resumed_info.output;
  EXPECT_EQ(
      nlohmann::json::parse(resumed_info.output.substr(resumed_info.output.find('{')))["keypoints"],
      map_info["keypoints"]);
}

TEST_F(Work, BadInputExitsOneAndWritesNoModel) {
  const fs::path video = Scene() / "video";
  const CommandResult intrinsics =
      Sextant("map reconstruct --input " + (video / "rgb.txt").string() + " --work " +
              work_.string() + " --intrinsics 525,525 --no-progress");
  EXPECT_EQ(intrinsics.exit_code, 1);
  EXPECT_THAT(intrinsics.output, HasSubstr("intrinsics"));
  const CommandResult colmap =
      Sextant("map reconstruct --input " + (video / "rgb.txt").string() + " --work " +
              work_.string() + " --colmap /no/such/colmap --no-progress");
  EXPECT_EQ(colmap.exit_code, 1);
  EXPECT_THAT(colmap.output, HasSubstr("apt-get install colmap"));
  const CommandResult missing = Sextant("map reconstruct --input " + (work_ / "none.mp4").string() +
                                        " --work " + work_.string() + " --no-progress");
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_THAT(missing.output, HasSubstr("no such file"));
  EXPECT_FALSE(fs::exists(work_ / "model"));
}

}  // namespace
