#include "sextant/record/frame_recorder.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <linux/videodev2.h>

#include <opencv2/core.hpp>

#include "sextant/capture/replay.h"
#include "sextant/capture/v4l2.h"
#include "sextant/core/error.h"
#include "sextant/fake_camera/fake_v4l2_device.h"
#include "sextant/testing/data.h"

namespace sextant::record {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

constexpr int kWidth = 64, kHeight = 48;

std::unique_ptr<FrameSource> OpenFakeCamera() {
  FakeV4l2Options fake;
  fake.generator = MakePatternFrameGenerator(kWidth, kHeight);
  fake.paced = false;
  fake.formats.push_back({V4L2_PIX_FMT_YUYV, {{kWidth, kHeight}}});
  V4l2Options options;
  options.width = kWidth;
  options.height = kHeight;
  return OpenV4l2(options, std::make_unique<FakeV4l2Device>(fake));
}

// Records `count` frames from the fake camera; returns them as the camera gave them.
std::vector<cv::Mat> RecordFrames(FrameRecorder* recorder, int count) {
  std::unique_ptr<FrameSource> camera = OpenFakeCamera();
  std::vector<cv::Mat> frames;
  cv::Mat gray;
  FrameStamp stamp;
  while (static_cast<int>(frames.size()) < count) {
    if (camera->Read(&gray, &stamp) != ReadStatus::kFrame) continue;
    recorder->Add(gray, stamp);
    frames.push_back(gray.clone());
  }
  return frames;
}

TEST(FrameRecorderTest, TheReplayReadsBackEveryFrameExactlyInOrder) {
  testing::ScratchDir dir;
  const fs::path out = dir / "room";
  std::vector<cv::Mat> recorded;
  {
    FrameRecorder recorder({.out = out});
    recorded = RecordFrames(&recorder, 12);
    // Until Finish() only the .part folder exists.
    EXPECT_FALSE(fs::exists(out));
    EXPECT_TRUE(fs::exists(recorder.part_path() / "rgb.txt"));
    recorder.Finish();
    EXPECT_EQ(recorder.frames(), 12u);
    EXPECT_EQ(recorder.sequence_gaps(), 0u);
  }
  EXPECT_TRUE(fs::exists(out / "rgb.txt"));
  EXPECT_FALSE(fs::exists(dir / "room.part"));

  ReplayOptions options;
  options.path = out / "rgb.txt";
  options.pacing = ReplayPacing::kAsFastAsPossible;
  std::unique_ptr<FrameSource> replay = OpenReplay(options);
  cv::Mat gray;
  FrameStamp stamp;
  double last_time_s = 0;
  for (std::size_t i = 0; i < recorded.size(); ++i) {
    ASSERT_EQ(replay->Read(&gray, &stamp), ReadStatus::kFrame) << "frame " << i;
    EXPECT_EQ(cv::norm(gray, recorded[i], cv::NORM_INF), 0) << "frame " << i << " differs";
    // Realtime stamps in seconds, as TUM lists hold them, and increasing.
    EXPECT_GT(stamp.source_time_s, 1e9) << "frame " << i;
    if (i > 0) {
      EXPECT_GT(stamp.source_time_s, last_time_s) << "frame " << i;
    }
    last_time_s = stamp.source_time_s;
  }
  EXPECT_EQ(replay->Read(&gray, &stamp), ReadStatus::kEndOfStream);
}

TEST(FrameRecorderTest, WithoutFinishNothingIsLeft) {
  testing::ScratchDir dir;
  {
    FrameRecorder recorder({.out = dir / "room"});
    RecordFrames(&recorder, 3);
  }
  EXPECT_TRUE(fs::is_empty(dir.path()));
}

TEST(FrameRecorderTest, RefusesAnExistingFolderUnlessReplacingAndThenOnlyAtTheEnd) {
  testing::ScratchDir dir;
  const fs::path out = dir / "room";
  fs::create_directories(out);
  testing::WriteText(out / "keep.txt", "an earlier recording");
  try {
    FrameRecorder recorder({.out = out});
    FAIL() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr(out.string() + ": exists"));
  }
  {
    FrameRecorder recorder({.out = out, .replace = true});
    RecordFrames(&recorder, 2);
    // The old recording survives until the new one is complete.
    EXPECT_TRUE(fs::exists(out / "keep.txt"));
    recorder.Finish();
  }
  EXPECT_FALSE(fs::exists(out / "keep.txt"));
  EXPECT_TRUE(fs::exists(out / "rgb.txt"));
  EXPECT_FALSE(fs::exists(dir / "room.old"));
}

TEST(FrameRecorderTest, NoFrameIsAnErrorAndAStalePartFolderIsReplaced) {
  testing::ScratchDir dir;
  fs::create_directories(dir / "room.part");
  testing::WriteText(dir / "room.part" / "junk", "from a killed recording");
  FrameRecorder recorder({.out = dir / "room"});
  EXPECT_FALSE(fs::exists(dir / "room.part" / "junk"));
  EXPECT_THROW(recorder.Finish(), InputError);
  EXPECT_FALSE(fs::exists(dir / "room"));
}

TEST(FrameRecorderTest, AFolderThatCannotBeMadeFailsNamingIt) {
  // Under a regular file nobody, root included, can make a folder.
  testing::ScratchDir dir;
  testing::WriteText(dir / "file", "x");
  EXPECT_THAT([&] { FrameRecorder recorder({.out = dir / "file" / "room"}); },
              ::testing::ThrowsMessage<IoError>(HasSubstr((dir / "file" / "room.part").string())));
}

TEST(FrameRecorderTest, OptionsNameTheBadField) {
  EXPECT_THAT([] { FrameRecorderOptions{}.Check(); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("record.out")));
  FrameRecorderOptions bad_compression{.out = "x"};
  bad_compression.png_compression = 12;
  EXPECT_THAT([&] { bad_compression.Check(); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("record.png_compression")));
}

}  // namespace
}  // namespace sextant::record
