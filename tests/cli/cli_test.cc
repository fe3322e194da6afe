// The `sextant` command line as a user runs it: exit codes, messages, files.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <fmt/format.h>
#include <array>
#include <cstdio>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <numbers>

#include "sextant/testing/data.h"
#include "sextant/testing/images.h"
#include "sextant/testing/run_command.h"

namespace {

using sextant::testing::CommandResult;

CommandResult Sextant(const std::string& args) {
  return sextant::testing::RunCommand(std::string(SEXTANT_CLI) + " " + args);
}

std::filesystem::path Quarter() {
  return sextant::testing::DataDir() / "strecha_fountain_P11_quarter";
}

// Builds the quarter fountain's map from its training split; false (with a failure) if not.
::testing::AssertionResult BuildQuarterMap(const std::filesystem::path& out) {
  const std::filesystem::path scene = Quarter();
  const CommandResult r = Sextant(
      "map build --no-progress --sfm " + (scene / "colmap/train_split/sparse_bin").string() +
      " --images " + (scene / "images").string() + " --out " + out.string());
  if (r.exit_code == 0) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << r.output;
}

// The cases that locate against the quarter fountain's map, built anew for each in `dir`.
class CliOnQuarterMap : public ::testing::Test {
 protected:
  void SetUp() override {
    scene = Quarter();
    ASSERT_FALSE(scene.empty());
    ASSERT_TRUE(BuildQuarterMap(dir / "q.smap"));
  }
  sextant::testing::ScratchDir dir;
  std::filesystem::path scene;
};

TEST(CliTest, HelpAndVersionExitZero) {
  EXPECT_EQ(Sextant("--help").exit_code, 0);
  EXPECT_EQ(Sextant("map build --help").exit_code, 0);
  const CommandResult version = Sextant("--version");
  EXPECT_EQ(version.exit_code, 0);
  EXPECT_NE(version.output.find("sextant 0."), std::string::npos) << version.output;
}

TEST(CliTest, UsageErrorsExitTwo) {
  EXPECT_EQ(Sextant("").exit_code, 2);
  EXPECT_EQ(Sextant("frobnicate").exit_code, 2);
  EXPECT_EQ(Sextant("map build --sfm x").exit_code, 2);  // --images and --out missing
  EXPECT_EQ(Sextant("map build --sfm x --images y --out z --th-v seven").exit_code, 2);
  EXPECT_EQ(Sextant("--log-level loud map info x").exit_code, 2);
}

TEST(CliTest, BuildInfoAndExportOnTheQuarterFountain) {
  sextant::testing::ScratchDir dir;
  const std::filesystem::path scene = Quarter();
  ASSERT_FALSE(scene.empty());
  const CommandResult build = Sextant(
      "map build --no-progress --sfm " + (scene / "colmap/train_split/sparse_bin").string() +
      " --images " + (scene / "images").string() + " --out " + (dir / "q.smap").string() +
      " --report " + (dir / "report").string());
  ASSERT_EQ(build.exit_code, 0) << build.output;
  for (const char* file :
       {"fig3_n_i1.png", "fig3_n_i1.svg", "fig3_n_i1.json", "fig4_n_i2.png",
        "fig6_per_image_th_d_5.png", "fig6_per_image_th_d_0.5.svg", "summary.json"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / "report" / file)) << file;
  }

  const CommandResult info = Sextant("map info --json " + (dir / "q.smap").string());
  ASSERT_EQ(info.exit_code, 0) << info.output;
  const nlohmann::json j = nlohmann::json::parse(info.output);
  ASSERT_TRUE(j["keypoints"].is_number_integer());
  ASSERT_TRUE(j["points_in"].is_number_integer());
  EXPECT_GT(j["keypoints"].get<int>(), 300);
  EXPECT_EQ(j["points_in"].get<int>(), 4457);
  const nlohmann::json summary =
      nlohmann::json::parse(std::ifstream(dir / "report" / "summary.json"));
  EXPECT_EQ(summary["points_in"], j["points_in"]);

  const CommandResult exported =
      Sextant("map export " + (dir / "q.smap").string() + " --ply " + (dir / "q.ply").string() +
              " --sfm " + (scene / "colmap/train_split/sparse_bin").string());
  ASSERT_EQ(exported.exit_code, 0) << exported.output;
  std::ifstream ply(dir / "q.ply");
  std::string magic;
  ply >> magic;
  EXPECT_EQ(magic, "ply");
}

TEST(CliTest, BadInputExitsOneWithAMessageAndWritesNothing) {
  sextant::testing::ScratchDir dir;
  const std::filesystem::path scene = Quarter();
  ASSERT_FALSE(scene.empty());
  // A model folder that does not exist.
  CommandResult r = Sextant("map build --sfm " + (dir / "nope").string() + " --images " +
                            (scene / "images").string() + " --out " + (dir / "m.smap").string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("nope"), std::string::npos) << r.output;
  // Images missing on disk.
  r = Sextant("map build --sfm " + (scene / "colmap/train_split/sparse_bin").string() +
              " --images " + dir.path().string() + " --out " + (dir / "m.smap").string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("0000.jpg"), std::string::npos) << r.output;
  // An image named in --exclude-images that the model does not have.
  r = Sextant("map build --sfm " + (scene / "colmap/train_split/sparse_bin").string() +
              " --images " + (scene / "images").string() + " --out " + (dir / "m.smap").string() +
              " --exclude-images 0042.jpg");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("0042.jpg"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "m.smap"));
  // A corrupt map.
  std::ofstream(dir / "junk.smap") << "SXTMAP\r\n this is not a map at all, just text";
  r = Sextant("map info " + (dir / "junk.smap").string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("junk.smap"), std::string::npos) << r.output;
  // The only file left is the junk map: no temporaries.
  int entries = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir.path())) ++entries;
  EXPECT_EQ(entries, 1);
}

TEST_F(CliOnQuarterMap, LocateAndEvalTheQuarterFountainQueries) {
  CommandResult r;
  {
    std::ofstream list(dir / "queries.txt");
    for (const char* name : {"0002.jpg", "0006.jpg", "0010.jpg"}) {
      list << (scene / "images" / name).string() << "\n";
    }
  }
  r = Sextant("locate --map " + (dir / "q.smap").string() + " --images " +
              (dir / "queries.txt").string() + " --out " + (dir / "poses.txt").string() +
              " --json " + (dir / "locate.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json report = nlohmann::json::parse(std::ifstream(dir / "locate.json"));
  EXPECT_EQ(report["registered"], 3);
  EXPECT_EQ(report["images"][0]["covariance"].size(), 36u);
  r = Sextant("eval --poses " + (dir / "poses.txt").string() + " --truth " +
              (scene / "cameras_w2c.txt").string() + " --report " + (dir / "locate.json").string() +
              " --json " + (dir / "eval.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json eval = nlohmann::json::parse(std::ifstream(dir / "eval.json"));
  EXPECT_EQ(eval["registration_rate"], 1.0);
  EXPECT_LE(eval["median_rotation_deg"].get<double>(), 0.05);
  EXPECT_LE(eval["median_translation_percent"].get<double>(), 0.1);
  // With Sim(3) alignment the errors stay small (the frames already agree).
  r = Sextant("eval --align --poses " + (dir / "poses.txt").string() + " --truth " +
              (scene / "cameras_w2c.txt").string());
  EXPECT_EQ(r.exit_code, 0) << r.output;
  const std::size_t at = r.output.find("scale ");
  ASSERT_NE(at, std::string::npos) << r.output;
  EXPECT_NEAR(std::stod(r.output.substr(at + 6)), 1.0, 1e-3) << r.output;
}

TEST_F(CliOnQuarterMap, LocateRefusesBadIntrinsicsAndReportsUnreadableImages) {
  CommandResult r;
  std::filesystem::create_directories(dir / "imgs");
  std::filesystem::copy_file(scene / "images" / "0002.jpg", dir / "imgs" / "0002.jpg");
  std::ofstream(dir / "imgs" / "broken.jpg") << "not a jpeg";
  sextant::testing::WriteBytes(dir / "imgs" / "huge.png",
                               sextant::testing::PngClaimingSize(40000, 40000));
  r = Sextant("locate --map " + (dir / "q.smap").string() + " --images " + (dir / "imgs").string() +
              " --intrinsics 689.87,691.04,abc,251.3 --out " + (dir / "p.txt").string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("'abc' is not a number"), std::string::npos) << r.output;
  r = Sextant("locate --map " + (dir / "q.smap").string() + " --images " + (dir / "imgs").string() +
              " --out " + (dir / "p.txt").string() + " --json " + (dir / "r.json").string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("broken.jpg: skipped: cannot decode the image"), std::string::npos)
      << r.output;
  // An image too large to decode is one bad image of the batch, not the batch's end.
  EXPECT_NE(r.output.find("huge.png: skipped: 40000 x 40000 is over the limit of "),
            std::string::npos)
      << r.output;
  // The readable image was still located and reported.
  const nlohmann::json report = nlohmann::json::parse(std::ifstream(dir / "r.json"));
  EXPECT_EQ(report["registered"], 1);
  ASSERT_EQ(report["images"].size(), 3u);
  for (const nlohmann::json& image : report["images"]) {
    if (image["name"] == "huge.png") {
      EXPECT_EQ(image["status"], "error");
      EXPECT_EQ(image["reason"], "40000 x 40000 is over the limit of 268435456 pixels");
    }
  }
  r = Sextant("eval --poses " + (dir / "missing.txt").string() + " --truth " +
              (scene / "cameras_w2c.txt").string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
}

// What real data met: a 100 Hz motion-capture truth with gaps, a run whose poses are fewer
// than the truth's samples, and a run that tracked nothing.
TEST(CliTest, EvalCountsFramesAndSurvivesGapsAndEmptyRuns) {
  sextant::testing::ScratchDir dir;
  {
    std::ofstream truth(dir / "groundtruth.txt");
    truth << "# timestamp tx ty tz qx qy qz qw\n";
    for (int i = 0; i < 300; ++i) {  // 100 Hz for 3 s, with a gap from 0.97 to 1.49 s
      const double t = i * 0.01;
      if (t > 0.965 && t < 1.495) continue;
      truth << fmt::format("{:.2f} {:.3f} 0 0 0 0 0 1\n", t, 0.1 * t);
    }
    std::ofstream frames(dir / "rgb.txt");
    for (int i = 0; i < 90; ++i) frames << fmt::format("{:.6f} rgb/{:03d}.png\n", i / 30.0, i);
    std::ofstream poses(dir / "poses.txt");
    for (int i = 0; i < 60;
         ++i) {  // 60 of the 90 frames tracked, 15 of them (1.0 to 1.47 s) in the gap
      const double t = i / 30.0;
      poses << fmt::format("{:.6f} {:.3f} 0 0 0 0 0 1\n", t, 0.1 * t);
    }
    std::ofstream(dir / "empty.txt") << "# nothing tracked\n";
  }
  CommandResult r = Sextant("eval --poses " + (dir / "poses.txt").string() + " --truth " +
                            (dir / "groundtruth.txt").string() + " --frames " +
                            (dir / "rgb.txt").string() + " --json " + (dir / "e.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("registered 60/90 (67%)"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("15 pose(s) without ground truth"), std::string::npos) << r.output;
  const nlohmann::json e = nlohmann::json::parse(std::ifstream(dir / "e.json"));
  EXPECT_EQ(e["queried"], 90);
  EXPECT_EQ(e["without_truth"].size(), 15u);
  EXPECT_LT(e["median_centre_m"].get<double>(), 1e-3);
  // The last 30 frames lost: from the last pose (59/30 s) to the last frame (89/30 s).
  EXPECT_NE(r.output.find("longest gap without a pose: 1.000 s (30 frame(s) lost"),
            std::string::npos)
      << r.output;
  EXPECT_NEAR(e["longest_gap"]["seconds"].get<double>(), 1.0, 1e-6);
  EXPECT_EQ(e["longest_gap"]["lost"], 30);
  // Without --frames the truth's samples are no frame count: only the poses are counted.
  r = Sextant("eval --poses " + (dir / "poses.txt").string() + " --truth " +
              (dir / "groundtruth.txt").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(r.output.find("/247"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("60 poses (give --frames"), std::string::npos) << r.output;
  // The picture of the run: trajectories and errors over time, the 30 untracked frames marked.
  r = Sextant("eval --poses " + (dir / "poses.txt").string() + " --truth " +
              (dir / "groundtruth.txt").string() + " --frames " + (dir / "rgb.txt").string() +
              " --plot " + (dir / "plot").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* chart : {"trajectory", "rotation_error", "centre_error"}) {
    for (const char* ext : {".png", ".svg", ".json"}) {
      EXPECT_TRUE(std::filesystem::exists(dir / "plot" / (std::string(chart) + ext)))
          << chart << ext;
    }
  }
  const nlohmann::json errors =
      nlohmann::json::parse(std::ifstream(dir / "plot" / "centre_error.json"));
  ASSERT_EQ(errors["series"].size(), 2u);  // the errors and the lost frames
  EXPECT_EQ(errors["series"][1]["name"], "lost (30 of 90 frames)");
  EXPECT_EQ(errors["series"][0]["values"].size(), 90u);
  // Nothing tracked: 0 of 90, no "nan", exit 0.
  r = Sextant("eval --poses " + (dir / "empty.txt").string() + " --truth " +
              (dir / "groundtruth.txt").string() + " --frames " + (dir / "rgb.txt").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("registered 0/90 (0%); no pose to compare"), std::string::npos)
      << r.output;
  EXPECT_EQ(r.output.find("nan"), std::string::npos) << r.output;
}

TEST(CliTest, EvalPaperRunsThePaperExperiment) {
  sextant::testing::ScratchDir dir;
  const std::filesystem::path scene = Quarter();
  ASSERT_FALSE(scene.empty());
  const CommandResult r = Sextant("eval --no-progress --paper " + scene.string() + " --out " +
                                  (dir / "paper").string() + " --repeats 3");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* file : {"table.md", "results.json", "fig8b_rotation_th_d.png",
                           "fig8d_translation_th_d.svg", "fig9_0002.png", "fig9_0006.png"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / "paper" / file)) << file;
  }
  const nlohmann::json results =
      nlohmann::json::parse(std::ifstream(dir / "paper" / "results.json"));
  EXPECT_EQ(results["repeats"], 3);
  EXPECT_EQ(results["results"].size(), 10u);  // th_v 4..7, five th_d, the defaults
  EXPECT_EQ(Sextant("eval").exit_code, 2);
  EXPECT_EQ(Sextant("eval --paper " + scene.string() + " --poses x --truth y").exit_code, 2);
}

TEST(CliTest, SynthWritesASceneAndRefusesANonEmptyFolder) {
  sextant::testing::ScratchDir dir;
  const std::string small =
      " --train-views 4 --query-views 2 --video-seconds 0.2 --width 160 --height 120 --fx 130 "
      "--fy 130 --cx 79.5 --cy 59.5 --no-progress";
  CommandResult r = Sextant("synth --out " + (dir / "scene").string() + small);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* file :
       {"train/cameras_w2c.txt", "train/colmap/sparse_txt/points3D.txt", "train/cloud.ply",
        "query/cameras_w2c.txt", "video/rgb.txt", "video/groundtruth.txt"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / "scene" / file)) << file;
  }
  r = Sextant("synth --out " + (dir / "scene").string() + small);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("--force"), std::string::npos) << r.output;
  EXPECT_EQ(Sextant("synth --out " + (dir / "scene").string() + small + " --force").exit_code, 0);
  EXPECT_EQ(Sextant("synth --out " + (dir / "other").string() + " --width -5").exit_code, 1);
}

TEST(CliTest, SynthRigWritesEachCameraAndRefusesABadRig) {
  sextant::testing::ScratchDir dir;
  const std::string small =
      " --train-views 2 --query-views 0 --video-seconds 0.4 --fps 5 --width 96 --height 72 "
      "--supersample 1 --rig-train-sets 2 --no-progress";
  CommandResult r = Sextant("synth --out " + (dir / "rig").string() + small +
                            " --rig stereo --rig-cover right:0.2 --rig-offset left:-0.05");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* file : {"rig/rig.yaml", "rig/body_groundtruth.txt", "rig/left/rgb.txt",
                           "rig/left/groundtruth.txt", "rig/left/cameras_w2c.txt",
                           "rig/right/frames/000001.png", "train/images/train_rig_001_right.png"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / "rig" / file)) << file;
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "rig" / "video"));
  const std::string rgb = sextant::testing::ReadFile(dir / "rig" / "rig" / "left" / "rgb.txt");
  EXPECT_NE(rgb.find("\n-0.050000 frames/000000.png\n"), std::string::npos) << rgb;
  const std::string yaml = sextant::testing::ReadFile(dir / "rig" / "rig" / "rig.yaml");
  EXPECT_NE(yaml.find("source: {type: replay, replay: {path: right/rgb.txt}}"), std::string::npos)
      << yaml;
  for (const char* bad :
       {" --rig quad", " --rig-cover right", " --rig stereo --rig-offset left",
        " --rig stereo --rig-offset front:1", " --rig 'a:0,0,0,0,0;a:0,0,0,9,0'"}) {
    r = Sextant("synth --out " + (dir / "bad").string() + small + bad);
    EXPECT_EQ(r.exit_code, 1) << bad << ": " << r.output;
    EXPECT_NE(r.output.find("rig"), std::string::npos) << bad << ": " << r.output;
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "bad" / "train"));
}

// A truth from another sensor of the rig: every estimate is the truth's pose turned by 3 degrees
// about the camera's x axis. --align leaves the 3 degrees; --sensor-offset finds and removes them.
TEST(CliTest, EvalSensorOffsetRemovesAFixedRotationBetweenCameraAndTruth) {
  sextant::testing::ScratchDir dir;
  {
    std::ofstream truth(dir / "groundtruth.txt"), poses(dir / "poses.txt");
    const Eigen::Quaterniond camera_in_sensor(
        Eigen::AngleAxisd(3 * std::numbers::pi / 180, Eigen::Vector3d::UnitX()));
    for (int i = 0; i < 30; ++i) {  // turning about y while walking a circle
      const double a = 0.2 * i;
      const Eigen::Quaterniond q(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()) *
                                 Eigen::AngleAxisd(0.3 * std::sin(a), Eigen::Vector3d::UnitX()));
      const Eigen::Quaterniond e = q * camera_in_sensor;  // world_from_cam
      const std::string centre = fmt::format("{:.9f} {:.9f} {:.9f}", std::cos(a), 0.0, std::sin(a));
      truth << fmt::format("{:.6f} {} {:.12f} {:.12f} {:.12f} {:.12f}\n", i / 30.0, centre, q.x(),
                           q.y(), q.z(), q.w());
      poses << fmt::format("{:.6f} {} {:.12f} {:.12f} {:.12f} {:.12f}\n", i / 30.0, centre, e.x(),
                           e.y(), e.z(), e.w());
    }
  }
  const std::string args = "eval --poses " + (dir / "poses.txt").string() + " --truth " +
                           (dir / "groundtruth.txt").string() + " --json " +
                           (dir / "e.json").string();
  CommandResult r = Sextant(args + " --align");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NEAR(nlohmann::json::parse(std::ifstream(dir / "e.json"))["median_rotation_deg"], 3, 1e-4);
  r = Sextant(args + " --align --sensor-offset");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("and the sensor offset: rotation 3.000 deg"), std::string::npos)
      << r.output;
  const nlohmann::json e = nlohmann::json::parse(std::ifstream(dir / "e.json"));
  EXPECT_LT(e["median_rotation_deg"].get<double>(), 1e-4);
  EXPECT_NEAR(e["sensor_offset"]["rotation_deg"].get<double>(), 3, 1e-6);
  EXPECT_LT(e["sensor_offset"]["translation_m"].get<double>(), 1e-6);
  // Only with --align: a usage error.
  EXPECT_EQ(Sextant(args + " --sensor-offset").exit_code, 2);
}

// Lines of a TUM list that name frames (not comments).
int ListedFrames(const std::filesystem::path& list) {
  std::ifstream in(list);
  int frames = 0;
  for (std::string line; std::getline(in, line);) frames += !line.empty() && line[0] != '#';
  return frames;
}

TEST(CliTest, RecordWritesAFolderTheReplayReadsAndRefusesToOverwrite) {
  sextant::testing::ScratchDir dir;
  const std::string out = (dir / "room").string();
  CommandResult r = Sextant("record --device fake: --out " + out + " --frames 10 --no-progress");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("recorded 10 frames of 640x480"), std::string::npos) << r.output;
  EXPECT_EQ(ListedFrames(dir / "room" / "rgb.txt"), 10);
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir / "room" / "rgb"),
                          std::filesystem::directory_iterator()),
            10);
  // The recording is a replay: sextant calibrate reads it (and finds no board in the pattern).
  r = Sextant("calibrate --input " + out + "/rgb.txt --board chessboard:9x6:0.025 --out " +
              (dir / "calib").string() + " --no-progress");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("10 frames read"), std::string::npos) << r.output;

  r = Sextant("record --device fake: --out " + out + " --frames 3 --no-progress");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find(out + ": exists"), std::string::npos) << r.output;
  EXPECT_EQ(ListedFrames(dir / "room" / "rgb.txt"), 10) << "the first recording was touched";
  r = Sextant("record --device fake: --out " + out + " --frames 3 --force --no-progress");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(ListedFrames(dir / "room" / "rgb.txt"), 3);
}

TEST(CliTest, RecordStopsCleanlyOnSigint) {
  sextant::testing::ScratchDir dir;
  const std::string out = (dir / "room").string();
  // Until a signal: the folder is complete after it, and no .part is left.
  const CommandResult r = sextant::testing::RunCommand(
      std::string(SEXTANT_CLI) + " record --device fake: --out " + out +
      " --no-progress & pid=$!; sleep 1.5; kill -INT $pid; wait $pid");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("stopped by a signal"), std::string::npos) << r.output;
  EXPECT_GT(ListedFrames(dir / "room" / "rgb.txt"), 5) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "room.part"));
}

TEST(CliTest, RecordErrorsNameTheDeviceOrOptionAndLeaveNothing) {
  sextant::testing::ScratchDir dir;
  const std::string out = " --out " + (dir / "room").string() + " --frames 3 --no-progress";
  for (const auto& [args, message] : std::vector<std::pair<std::string, std::string>>{
           {"--device /dev/sextant-no-such-camera", "/dev/sextant-no-such-camera: cannot open"},
           {"--device 'fake:?colour=1'", "colour"},
           {"--device fake: --size 640", "--size '640'"},
           {"--device fake: --size 320x240", "320x240"},
           {"--device fake: --format H264", "--format 'H264'"},
           {"--device fake: --png-compression 11", "png_compression"}}) {
    const CommandResult r = Sextant("record " + args + out);
    EXPECT_EQ(r.exit_code, 1) << args << "\n" << r.output;
    EXPECT_NE(r.output.find(message), std::string::npos) << args << "\n" << r.output;
    EXPECT_TRUE(std::filesystem::is_empty(dir.path())) << args << " left files";
  }
}

}  // namespace

namespace {

TEST(CliTest, SecurityMakesAKeystoreAndEnclavesForEachProgramAndRefusesBadOnes) {
  sextant::testing::ScratchDir dir;
  const std::string keystore = (dir / "keys").string();
  ASSERT_EQ(Sextant("security create-keystore " + keystore).exit_code, 0);
  const CommandResult tracker = Sextant("security create-enclave " + keystore +
                                        " /robot/sextantd --camera front --camera back "
                                        "--domain 3 --domain 4");
  ASSERT_EQ(tracker.exit_code, 0) << tracker.output;
  EXPECT_NE(tracker.output.find("publish: rt/front/pose rt/front/pose_cov front/camera_pose "
                                "front/status rt/front/map_points rt/back/pose"),
            std::string::npos)
      << tracker.output;
  EXPECT_NE(tracker.output.find("subscribe: rt/initialpose rt/tf"), std::string::npos);
  EXPECT_NE(tracker.output.find("domains: 3 4"), std::string::npos);
  const CommandResult rviz =
      Sextant("security create-enclave " + keystore + " /robot/rviz --program operator");
  ASSERT_EQ(rviz.exit_code, 0) << rviz.output;
  EXPECT_NE(rviz.output.find("publish: rt/initialpose\n"), std::string::npos) << rviz.output;
  EXPECT_EQ(rviz.output.find("subscribe:"), std::string::npos) << rviz.output;
  const CommandResult check = Sextant("security check " + keystore + "/enclaves/robot/sextantd");
  EXPECT_EQ(check.exit_code, 0) << check.output;

  // Refused, each with its reason, and nothing made.
  for (const auto& [args, message] : std::vector<std::pair<std::string, std::string>>{
           {"create-keystore " + keystore, "exists and is not an empty folder"},
           {"create-enclave " + keystore + " /robot/thing", "--program: needed"},
           {"create-enclave " + keystore + " /robot/x --program radar",
            "--program: 'radar' is not one of"},
           {"create-enclave " + keystore + " robot/echo", "is not a ROS enclave name"},
           {"create-enclave " + keystore + " /robot/sextantd", "this enclave exists already"},
           {"create-enclave " + (dir / "nothing").string() + " /echo", "missing: not a keystore"},
           {"check " + keystore + "/enclaves/robot/nobody", "no such enclave folder"},
       }) {
    const CommandResult r = Sextant("security " + args);
    EXPECT_EQ(r.exit_code, 1) << args << ": " << r.output;
    EXPECT_NE(r.output.find(message), std::string::npos) << args << ": " << r.output;
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "keys/enclaves/robot/x"));
  EXPECT_FALSE(std::filesystem::exists(dir / "nothing"));
}

}  // namespace
