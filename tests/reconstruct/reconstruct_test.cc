// The reconstruction's pieces without COLMAP: option checks, frame selection on synthetic
// images, resume markers, and the pipeline's error paths with a stand-in colmap script.
#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cstdlib>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "sextant/core/error.h"
#include "sextant/reconstruct/frame_selection.h"
#include "sextant/reconstruct/reconstruct.h"
#include "sextant/reconstruct/stages.h"
#include "sextant/reconstruct/subprocess.h"
#include "sextant/sfm/colmap.h"
#include "sextant/testing/data.h"
#include "sextant/testing/errors.h"

namespace sextant::reconstruct {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;

// Texture that a shift changes everywhere: smoothed noise.
cv::Mat Texture(int seed) {
  cv::Mat image(240, 320, CV_8UC1);
  cv::RNG rng(static_cast<std::uint64_t>(seed));
  rng.fill(image, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(image, image, cv::Size(0, 0), 1.5);
  cv::normalize(image, image, 0, 255, cv::NORM_MINMAX);
  return image;
}

cv::Mat Shifted(const cv::Mat& image, int dx) {
  cv::Mat out;
  const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, dx, 0, 1, 0);
  cv::warpAffine(image, out, shift, image.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
  return out;
}

using testing::InputErrorOf;

TEST(Options, CheckNamesTheField) {
  ReconstructOptions o;
  o.input = "in";
  o.work = "work";
  EXPECT_NO_THROW(o.Check());
  auto bad = [&](auto change) {
    ReconstructOptions copy = o;
    change(copy);
    return InputErrorOf([&] { copy.Check(); });
  };
  EXPECT_THAT(bad([](auto& c) { c.frames.every = 0; }), HasSubstr("every"));
  EXPECT_THAT(bad([](auto& c) { c.frames.min_relative_sharpness = 2; }),
              HasSubstr("min_relative_sharpness"));
  EXPECT_THAT(bad([](auto& c) { c.frames.min_difference = -1; }), HasSubstr("min_difference"));
  EXPECT_THAT(bad([](auto& c) { c.intrinsics = "525,525,320"; }), HasSubstr("intrinsics"));
  EXPECT_THAT(bad([](auto& c) { c.intrinsics = "525,x,320,240"; }), HasSubstr("intrinsics"));
  EXPECT_THAT(bad([](auto& c) { c.intrinsics = "-1,525,320,240"; }), HasSubstr("intrinsics"));
  EXPECT_THAT(bad([](auto& c) { c.scale_from = "distance:a.png,b.png"; }), HasSubstr("scale_from"));
  EXPECT_THAT(bad([](auto& c) { c.scale_from = "distance:a.png,b.png,-2"; }),
              HasSubstr("scale_from"));
  EXPECT_THAT(bad([](auto& c) { c.scale_from = "/no/such/poses.txt"; }), HasSubstr("scale_from"));
  EXPECT_THAT(bad([](auto& c) { c.sequential_overlap = 0; }), HasSubstr("sequential_overlap"));
  EXPECT_THAT(bad([](auto& c) { c.work.clear(); }), HasSubstr("work"));
}

TEST(FrameSelection, SkipsBlurredAndRedundantFrames) {
  testing::ScratchDir dir;
  const fs::path in = dir.path() / "in";
  fs::create_directories(in);
  const cv::Mat base = Texture(1);
  cv::Mat blurred;
  cv::GaussianBlur(Shifted(base, 20), blurred, cv::Size(0, 0), 4);
  // 00 sharp; 01 the same (redundant); 02 moved; 03 blurred; 04 moved again; 05 nearly 04.
  cv::imwrite((in / "00.png").string(), base);
  cv::imwrite((in / "01.png").string(), base);
  cv::imwrite((in / "02.png").string(), Shifted(base, 10));
  cv::imwrite((in / "03.png").string(), blurred);
  cv::imwrite((in / "04.png").string(), Shifted(base, 30));
  cv::Mat almost = Shifted(base, 30);
  almost.at<std::uint8_t>(5, 5) ^= 1;
  cv::imwrite((in / "05.png").string(), almost);

  FrameSelectionOptions options;
  const FrameSelection s = SelectFrames(in, options, dir.path() / "images", false);
  EXPECT_EQ(s.read, 6u);
  EXPECT_EQ(s.blurred, 1u);
  EXPECT_EQ(s.redundant, 2u);
  ASSERT_EQ(s.kept.size(), 3u);
  EXPECT_EQ(s.kept[0].name, "00.png");
  EXPECT_EQ(s.kept[1].name, "02.png");
  EXPECT_EQ(s.kept[2].name, "04.png");
  // Numeric file names are timestamps (TUM's), for --scale-from.
  ASSERT_TRUE(s.kept[1].timestamp);
  EXPECT_DOUBLE_EQ(*s.kept[1].timestamp, 2);
  for (const SelectedFrame& f : s.kept) EXPECT_TRUE(fs::exists(dir.path() / "images" / f.name));
  EXPECT_FALSE(fs::exists(dir.path() / "images" / "01.png"));

  // --every 2 samples 00 02 04 before filtering; 0 thresholds keep them all.
  options.every = 2;
  options.min_difference = 0;
  options.min_relative_sharpness = 0;
  const FrameSelection every = SelectFrames(in, options, dir.path() / "images", false);
  ASSERT_EQ(every.kept.size(), 3u);
  EXPECT_EQ(every.kept[2].name, "04.png");

  // The list written for later stages reads back.
  WriteFrameList(s.kept, dir.path() / "frames.txt");
  const std::vector<SelectedFrame> back = ReadFrameList(dir.path() / "frames.txt");
  ASSERT_EQ(back.size(), 3u);
  EXPECT_EQ(back[2].name, "04.png");
  EXPECT_EQ(back[2].source, (in / "04.png").string());
}

TEST(FrameSelection, ListGivesTimestamps) {
  testing::ScratchDir dir;
  fs::create_directories(dir.path() / "rgb");
  std::ofstream list(dir.path() / "rgb.txt");
  list << "# timestamp filename\n";
  for (int i = 0; i < 3; ++i) {
    cv::imwrite((dir.path() / "rgb" / fmt::format("f{}.png", i)).string(),
                Shifted(Texture(2), 10 * i));
    list << fmt::format("{}.5 rgb/f{}.png\n", 100 + i, i);
  }
  list.close();
  const FrameSelection s = SelectFrames(dir.path() / "rgb.txt", {}, dir.path() / "images", false);
  ASSERT_EQ(s.kept.size(), 3u);
  ASSERT_TRUE(s.kept[2].timestamp);
  EXPECT_DOUBLE_EQ(*s.kept[2].timestamp, 102.5);
}

// A real video file: MJPEG in AVI (OpenCV's own writer), read through the codecs plugin as
// `sextant map reconstruct --input room.avi` reads it.
TEST(FrameSelection, VideoFramesAreSampledTimedAndWrittenAsPng) {
  testing::ScratchDir dir;
  const fs::path video = dir.path() / "room.avi";
  {
    cv::VideoWriter writer(video.string(), cv::CAP_OPENCV_MJPEG,
                           cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10, cv::Size(320, 240));
    ASSERT_TRUE(writer.isOpened());
    for (int i = 0; i < 12; ++i) {
      cv::Mat frame;
      cv::cvtColor(Shifted(Texture(3), 6 * i), frame, cv::COLOR_GRAY2BGR);
      writer.write(frame);
    }
  }
  FrameSelectionOptions options;
  options.every = 3;
  const FrameSelection s = SelectFrames(video, options, dir.path() / "images", false);
  EXPECT_EQ(s.read, 4u);
  EXPECT_EQ(s.unreadable, 0u);
  ASSERT_EQ(s.kept.size(), 4u);
  for (std::size_t k = 0; k < s.kept.size(); ++k) {
    const SelectedFrame& f = s.kept[k];
    EXPECT_EQ(f.source, fmt::format("frame {}", 3 * k));
    // index / fps, for --scale-from poses.txt
    ASSERT_TRUE(f.timestamp) << f.name;
    EXPECT_NEAR(*f.timestamp, 0.3 * static_cast<double>(k), 1e-9) << f.name;
    const cv::Mat written =
        cv::imread((dir.path() / "images" / f.name).string(), cv::IMREAD_GRAYSCALE);
    ASSERT_EQ(written.size(), cv::Size(320, 240)) << f.name;
    // JPEG-compressed, so not exact: the written frame is the video's, not another one.
    cv::Mat expected = Shifted(Texture(3), 6 * 3 * static_cast<int>(k)), difference;
    cv::absdiff(written, expected, difference);
    EXPECT_LT(cv::mean(difference)[0], 4) << f.name;
  }
}

TEST(FrameSelection, BadInputIsAnInputError) {
  testing::ScratchDir dir;
  EXPECT_THAT(InputErrorOf([&] { SelectFrames(dir.path() / "none", {}, dir.path() / "i", false); }),
              HasSubstr("no such file"));
  fs::create_directories(dir.path() / "empty");
  EXPECT_THAT(
      InputErrorOf([&] { SelectFrames(dir.path() / "empty", {}, dir.path() / "i", false); }),
      HasSubstr("no images"));
  fs::create_directories(dir.path() / "corrupt");
  std::ofstream(dir.path() / "corrupt" / "a.png") << "not a png";
  EXPECT_THAT(
      InputErrorOf([&] { SelectFrames(dir.path() / "corrupt", {}, dir.path() / "i", false); }),
      HasSubstr("no frame could be read"));
  std::ofstream(dir.path() / "video.mp4") << "not a video";
  EXPECT_THAT(
      InputErrorOf([&] { SelectFrames(dir.path() / "video.mp4", {}, dir.path() / "i", false); }),
      HasSubstr("video"));
}

TEST(StageMarkers, DoneOnlyWithTheSameArguments) {
  testing::ScratchDir dir;
  const StageMarkers markers(dir.path());
  EXPECT_FALSE(markers.Done("features", "a 1"));
  markers.MarkDone("features", "a 1\nb 2", 12.5);
  ASSERT_TRUE(markers.Done("features", "a 1\nb 2"));
  EXPECT_DOUBLE_EQ(*markers.Done("features", "a 1\nb 2"), 12.5);
  EXPECT_FALSE(markers.Done("features", "a 1\nb 3"));
  markers.Clear("features");
  EXPECT_FALSE(markers.Done("features", "a 1\nb 2"));
}

TEST(Subprocess, RunsWithoutAShellAndLogs) {
  testing::ScratchDir dir;
  const std::optional<fs::path> sh = FindProgram("sh");
  ASSERT_TRUE(sh);
  const fs::path log = dir.path() / "log";
  EXPECT_EQ(RunProcess({sh->string(), "-c", "echo out; echo err >&2; echo $MARK; exit 3"}, log,
                       {"MARK=marked"}),
            3);
  EXPECT_EQ(TailOfFile(log, 2), "  err\n  marked\n");
  EXPECT_FALSE(FindProgram("sextant-no-such-program"));
  EXPECT_FALSE(FindProgram("/no/such/program"));
}

// A stand-in for colmap: logs its calls; the mapper copies $FAKE_MODEL into sparse/0; "fail"
// in $FAKE_FAIL makes the named command fail.
fs::path WriteFakeColmap(const fs::path& dir) {
  const fs::path script = dir / "colmap";
  std::ofstream(script) << R"(#!/bin/sh
echo "$1" >> "$FAKE_CALLS"
if [ "$1" = "$FAKE_FAIL" ]; then echo "fake $1: something broke"; exit 3; fi
case "$1" in
  feature_extractor) shift; while [ $# -gt 0 ]; do
      [ "$1" = --database_path ] && echo features > "$2"; shift; done ;;
  mapper) shift; while [ $# -gt 0 ]; do
      [ "$1" = --output_path ] && cp -r "$FAKE_MODEL" "$2/0"; shift; done ;;
esac
exit 0
)";
  ::chmod(script.c_str(), 0755);
  return script;
}

Reconstruction ModelWithImages(int count) {
  Reconstruction r;
  Camera c;
  c.width = 320;
  c.height = 240;
  c.fx = c.fy = 300;
  c.cx = 159.5;
  c.cy = 119.5;
  r.cameras[1] = c;
  for (int i = 0; i < count; ++i) {
    Image image;
    image.id = static_cast<std::uint32_t>(i + 1);
    image.camera_id = 1;
    image.name = fmt::format("{:02d}.png", i * 2);
    image.cam_from_world.translation = Eigen::Vector3d(0.1 * i, 0.02 * i * i, 0);
    r.images[image.id] = image;
  }
  return r;
}

class FakeColmap : public ::testing::Test {
 protected:
  void SetUp() override {
    input_ = dir_.path() / "in";
    fs::create_directories(input_);
    for (int i = 0; i < 6; ++i) {
      cv::imwrite((input_ / fmt::format("{:02d}.png", i)).string(), Shifted(Texture(3), 8 * i));
    }
    options_.input = input_;
    options_.work = dir_.path() / "work";
    options_.colmap = WriteFakeColmap(dir_.path()).string();
    options_.show_progress = false;
    calls_ = dir_.path() / "calls";
    ::setenv("FAKE_CALLS", calls_.c_str(), 1);
    ::setenv("FAKE_FAIL", "", 1);
    UseModelWith(4);
  }
  void UseModelWith(int images) {
    const fs::path model = dir_.path() / fmt::format("model{}", images);
    fs::create_directories(model);
    WriteColmapText(ModelWithImages(images), model);
    ::setenv("FAKE_MODEL", model.c_str(), 1);
  }
  std::string Calls() {
    std::string text = testing::ReadFile(calls_);
    fs::remove(calls_);
    return text;
  }

  testing::ScratchDir dir_;
  fs::path input_, calls_;
  ReconstructOptions options_;
};

TEST_F(FakeColmap, ResumesFromTheFirstChangedStage) {
  options_.frames.every = 2;
  const ReconstructReport first = Reconstruct(options_);
  EXPECT_EQ(Calls(), "feature_extractor\nsequential_matcher\nmapper\n");
  EXPECT_EQ(first.frames_given, 3u);
  EXPECT_EQ(first.registered, 4u);
  EXPECT_TRUE(fs::exists(options_.work / "model" / "images.bin"));
  EXPECT_TRUE(fs::exists(options_.work / "report.json"));
  EXPECT_TRUE(fs::exists(options_.work / "stages" / "mapper.done"));

  // The same arguments: nothing runs again.
  const ReconstructReport second = Reconstruct(options_);
  EXPECT_EQ(Calls(), "");
  ASSERT_EQ(second.stages.size(), 5u);
  EXPECT_TRUE(second.stages[3].resumed);
  EXPECT_EQ(second.frames_given, 3u);

  // A matching option changes: matching and mapping run again, not extraction.
  options_.sequential_overlap = 3;
  Reconstruct(options_);
  EXPECT_EQ(Calls(), "sequential_matcher\nmapper\n");

  // Fixed intrinsics change the extraction and everything after it.
  options_.intrinsics = "300,300,159.5,119.5";
  Reconstruct(options_);
  EXPECT_EQ(Calls(), "feature_extractor\nsequential_matcher\nmapper\n");
  EXPECT_THAT(testing::ReadFile(options_.work / "stages" / "features.done"),
              HasSubstr("300,300,160,120"));  // COLMAP's corner-origin principal point

  // A distance scale: the two centres end up that far apart.
  options_.scale_from = "distance:00.png,02.png,2.5";
  const ReconstructReport scaled = Reconstruct(options_);
  EXPECT_EQ(Calls(), "");
  const Reconstruction model = ReadColmap(options_.work / "model");
  const double distance = (model.FindImageByName("00.png")->cam_from_world.Centre() -
                           model.FindImageByName("02.png")->cam_from_world.Centre())
                              .norm();
  EXPECT_NEAR(distance, 2.5, 1e-9);
  ASSERT_TRUE(scaled.alignment);
}

TEST_F(FakeColmap, TheMapperAcceptsTheGivenDistortionCoefficients) {
  // Small coefficients: COLMAP's own bound on them (1) stays.
  options_.intrinsics = "300,300,159.5,119.5,0.1,-0.05,0.001,0.002";
  Reconstruct(options_);
  EXPECT_THAT(testing::ReadFile(options_.work / "stages" / "mapper.done"),
              Not(HasSubstr("max_extra_param")));
  // TUM's Kinect has k3 = 1.1633, beyond COLMAP's bound: the mapper registered no image with
  // it, so the bound is raised above the largest coefficient.
  options_.intrinsics = "300,300,159.5,119.5,0.2624,-0.9531,-0.0054,0.0026,1.1633";
  Reconstruct(options_);
  EXPECT_THAT(testing::ReadFile(options_.work / "stages" / "mapper.done"),
              HasSubstr("--Mapper.max_extra_param\n2.3266"));
}

TEST_F(FakeColmap, MatcherAndLoopClosureChooseColmapsCommands) {
  options_.matcher = "exhaustive";
  Reconstruct(options_);
  EXPECT_EQ(Calls(), "feature_extractor\nexhaustive_matcher\nmapper\n");
  // Back to sequential, with a tree built from the frames' own features first: extraction is
  // kept, matching and mapping run again.
  options_.matcher = "sequential";
  options_.loop_closure = true;
  Reconstruct(options_);
  EXPECT_EQ(Calls(), "vocab_tree_builder\nsequential_matcher\nmapper\n");
  // Loop detection is sequential matching's.
  options_.matcher = "exhaustive";
  EXPECT_THAT(InputErrorOf([&] { Reconstruct(options_); }), HasSubstr("matcher"));
  options_.loop_closure = false;
  options_.matcher = "pairs";
  EXPECT_THAT(InputErrorOf([&] { Reconstruct(options_); }), HasSubstr("matcher: expected"));
}

TEST_F(FakeColmap, FailedStageShowsItsLogAndLeavesNoOutput) {
  Reconstruct(options_);
  Calls();
  ::setenv("FAKE_FAIL", "sequential_matcher", 1);
  options_.sequential_overlap = 4;
  const std::string error = InputErrorOf([&] { Reconstruct(options_); });
  EXPECT_THAT(error, HasSubstr("something broke"));
  EXPECT_THAT(error, HasSubstr((options_.work / "logs" / "matches.log").string()));
  EXPECT_FALSE(fs::exists(options_.work / "model"));
  EXPECT_FALSE(fs::exists(options_.work / "report.json"));
  EXPECT_FALSE(fs::exists(options_.work / "stages" / "matches.done"));
}

TEST_F(FakeColmap, TooFewRegisteredImagesIsAnError) {
  UseModelWith(2);
  EXPECT_THAT(InputErrorOf([&] { Reconstruct(options_); }), HasSubstr("registered 2 of"));
  EXPECT_FALSE(fs::exists(options_.work / "model"));
  EXPECT_FALSE(fs::exists(options_.work / "report.json"));
}

TEST_F(FakeColmap, MissingColmapNamesThePackage) {
  options_.colmap = (dir_.path() / "no-colmap").string();
  EXPECT_THAT(InputErrorOf([&] { Reconstruct(options_); }), HasSubstr("apt-get install colmap"));
  options_.colmap = "colmap";
  const std::string path = std::getenv("PATH");
  ::setenv("PATH", dir_.path().c_str(), 1);  // holds only the fake, as "colmap": rename it
  fs::rename(dir_.path() / "colmap", dir_.path() / "not-colmap");
  const std::string error = InputErrorOf([&] { Reconstruct(options_); });
  ::setenv("PATH", path.c_str(), 1);
  EXPECT_THAT(error, HasSubstr("apt-get install colmap"));
  EXPECT_FALSE(fs::exists(options_.work / "model"));
}

}  // namespace
}  // namespace sextant::reconstruct
