// `sextant synth --board` then `sextant calibrate`, as a user runs them: the true intrinsics
// come back, the outputs are the forms Sextant takes, and bad input exits 1 writing nothing.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <sstream>

#include "intrinsics_match.h"
#include "sextant/core/intrinsics.h"
#include "sextant/synth/dataset.h"
#include "sextant/testing/data.h"
#include "sextant/testing/run_command.h"

namespace {

using ::testing::HasSubstr;

using sextant::testing::CommandResult;

CommandResult Sextant(const std::string& args) {
  return sextant::testing::RunCommand(std::string(SEXTANT_CLI) + " " + args);
}

nlohmann::json ReadJson(const std::filesystem::path& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

// The camera of truth.json or calibration.json (the intrinsics by name; calibration.json
// names the model, truth.json's is in its --intrinsics text).
sextant::Camera CameraFromJson(const nlohmann::json& j) {
  sextant::Camera c =
      j.contains("model")
          ? sextant::CameraFromFields(sextant::CameraModelFromName(j["model"].get<std::string>()),
                                      j["intrinsics"].get<std::map<std::string, double>>())
          : sextant::ParseIntrinsics(j["intrinsics_argument"].get<std::string>());
  c.width = j["image_size"]["width"];
  c.height = j["image_size"]["height"];
  return c;
}

constexpr const char* kBoard = "chessboard:9x6:0.025";

TEST(CalibrateCliTest, RecoversTheRenderedCamera) {
  sextant::testing::ScratchDir dir;
  const CommandResult synth = Sextant(
      std::string("synth --no-progress --board ") + kBoard + " --board-views 22 --supersample 2 " +
      "--fx 520 --fy 522 --cx 327.5 --cy 236 --k1 -0.12 --k2 0.05 --p1 0.001 --p2 -0.0008 " +
      "--out " + (dir / "board").string());
  ASSERT_EQ(synth.exit_code, 0) << synth.output;
  const sextant::Camera truth = CameraFromJson(ReadJson(dir / "board/truth.json"));
  EXPECT_EQ(truth.fx, 520);

  const std::string images = (dir / "board/images").string();
  const CommandResult run = Sextant("calibrate --no-progress --input " + images + " --board " +
                                    kBoard + " --out " + (dir / "out").string());
  ASSERT_EQ(run.exit_code, 0) << run.output;
  std::cout << run.output;
  const nlohmann::json report = ReadJson(dir / "out/calibration.json");
  const sextant::Camera found = CameraFromJson(report);
  EXPECT_TRUE(sextant::testing::IntrinsicsMatch(truth, found)) << run.output;
  EXPECT_LT(report["rms_px"].get<double>(), 0.3);
  EXPECT_EQ(report["frames"]["read"], 22);
  EXPECT_EQ(report["frames"]["with_board"], 22);
  EXPECT_GE(report["frames"]["kept"].get<int>(), 20);
  EXPECT_GT(report["coverage"].get<double>(), 0.3);
  for (const char* p : {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"}) {
    EXPECT_GT(report["std_dev"][p].get<double>(), 0) << p;
  }
  // sextant locate's --intrinsics value, printed and stored; the daemon's YAML section.
  std::ifstream txt(dir / "out/intrinsics.txt");
  std::string argument;
  std::getline(txt, argument);
  EXPECT_EQ(argument, report["intrinsics_argument"]);
  EXPECT_THAT(run.output, HasSubstr("--intrinsics " + argument));
  EXPECT_THAT(sextant::testing::ReadFile(dir / "out/intrinsics.yaml"),
              HasSubstr("\nintrinsics:\n  model: OPENCV\n  fx: "));

  // The same frames with a cap and a step: fewer views, the camera still close.
  const CommandResult capped =
      Sextant("calibrate --no-progress --step 2 --max-frames 8 --input " + images + " --board " +
              kBoard + " --out " + (dir / "capped").string());
  ASSERT_EQ(capped.exit_code, 0) << capped.output;
  const nlohmann::json c = ReadJson(dir / "capped/calibration.json");
  EXPECT_EQ(c["frames"]["read"], 11);
  EXPECT_EQ(c["frames"]["kept"], 8);
  EXPECT_EQ(c["frames"]["over_max_frames"], 3);

  // Too few usable views: nothing is written.
  const CommandResult few =
      Sextant("calibrate --no-progress --step 4 --min-views 8 --input " + images + " --board " +
              kBoard + " --out " + (dir / "failed").string());
  EXPECT_EQ(few.exit_code, 1) << few.output;
  EXPECT_THAT(few.output, HasSubstr(images + ": only 6 usable views of the board (6 frames read"));
  EXPECT_FALSE(std::filesystem::exists(dir / "failed"));
}

// The same journey with a 190-degree fisheye: auto chooses the fisheye model, and its outputs
// are the forms the other programs read.
TEST(CalibrateCliTest, RecoversARenderedFisheye) {
  sextant::testing::ScratchDir dir;
  const CommandResult synth =
      Sextant(std::string("synth --no-progress --board ") + kBoard +
              " --board-views 20 --supersample 2 --width 1280 --height 960 --intrinsics "
              "fisheye:362,361,641.5,478.5,-0.012,0.003,-0.0005,0.0001 --out " +
              (dir / "board").string());
  ASSERT_EQ(synth.exit_code, 0) << synth.output;
  const sextant::Camera truth = CameraFromJson(ReadJson(dir / "board/truth.json"));
  ASSERT_EQ(truth.model, sextant::CameraModel::kOpenCVFisheye);
  const CommandResult run =
      Sextant("calibrate --no-progress --input " + (dir / "board/images").string() + " --board " +
              kBoard + " --out " + (dir / "out").string());
  ASSERT_EQ(run.exit_code, 0) << run.output;
  std::cout << run.output;
  const nlohmann::json report = ReadJson(dir / "out/calibration.json");
  EXPECT_EQ(report["lens"], "fisheye");
  EXPECT_EQ(report["model"], "OPENCV_FISHEYE");
  EXPECT_EQ(report["fits"].size(), 4u);
  const sextant::Camera found = CameraFromJson(report);
  EXPECT_TRUE(sextant::testing::IntrinsicsMatch(truth, found, 0.2)) << run.output;
  EXPECT_LT(report["rms_px"].get<double>(), 0.3);
  for (const char* p : {"fx", "fy", "cx", "cy", "k1", "k2", "k3", "k4"}) {
    EXPECT_GT(report["std_dev"][p].get<double>(), 0) << p;
  }
  const std::string argument = report["intrinsics_argument"];
  EXPECT_THAT(argument, ::testing::StartsWith("OPENCV_FISHEYE:"));
  EXPECT_EQ(sextant::ParseIntrinsics(argument).model, sextant::CameraModel::kOpenCVFisheye);
  EXPECT_THAT(sextant::testing::ReadFile(dir / "out/intrinsics.yaml"),
              HasSubstr("\nintrinsics:\n  model: OPENCV_FISHEYE\n  fx: "));
  // Asked for a pinhole, the same views fit far worse.
  const CommandResult pinhole = Sextant("calibrate --no-progress --model pinhole4 --input " +
                                        (dir / "board/images").string() + " --board " + kBoard +
                                        " --out " + (dir / "pinhole").string());
  ASSERT_EQ(pinhole.exit_code, 0) << pinhole.output;
  EXPECT_GT(ReadJson(dir / "pinhole/calibration.json")["rms_px"].get<double>(),
            3 * report["rms_px"].get<double>());
}

TEST(CalibrateCliTest, BadInputExitsOneAndWritesNothing) {
  sextant::testing::ScratchDir dir;
  std::filesystem::create_directories(dir / "noise");
  for (int i = 0; i < 3; ++i) {
    cv::Mat image(120, 160, CV_8UC3);
    cv::randu(image, 0, 255);
    sextant::synth::WritePng(image, dir / "noise" / ("n" + std::to_string(i) + ".png"));
  }
  sextant::testing::WriteText(dir / "clip.mp4", "not a video");
  const std::string out = " --out " + (dir / "out").string();
  for (auto [args, message] : {
           std::pair{"--input " + (dir / "noise").string() + " --board chessboard:9x6:0.025",
                     (dir / "noise").string() + ": the board chessboard:9x6:0.025 is in none of "
                                                "the 3 frames read"},
           {"--input " + (dir / "missing").string() + " --board chessboard:9x6:0.025",
            (dir / "missing").string() + ": no such file or folder"},
           {"--input " + (dir / "clip.mp4").string() + " --board chessboard:9x6:0.025",
            (dir / "clip.mp4").string() + ": cannot open as a video"},
           {"--input " + (dir / "noise").string() + " --board chessboard:9x6",
            "board 'chessboard:9x6': a chessboard has 3 fields"},
           {"--input " + (dir / "noise").string() + " --board chessboard:9x6:0.025 --step 0",
            "step must be in"},

       }) {
    const CommandResult r = Sextant("calibrate --no-progress " + args + out);
    EXPECT_EQ(r.exit_code, 1) << args << "\n" << r.output;
    EXPECT_THAT(r.output, HasSubstr(message)) << args;
    EXPECT_FALSE(std::filesystem::exists(dir / "out")) << args;
  }
  EXPECT_EQ(Sextant("calibrate --input x --board chessboard:9x6:0.025").exit_code, 2);  // no --out
  const CommandResult model =
      Sextant("calibrate --input x --board chessboard:9x6:0.025 --model fov" + out);
  EXPECT_EQ(model.exit_code, 2);
  EXPECT_THAT(model.output, HasSubstr("fov not in {auto,pinhole4,pinhole5,rational,fisheye}"));
  EXPECT_FALSE(std::filesystem::exists(dir / "out"));
}

}  // namespace
