// The fake camera a "fake:" device string describes, driven through the V4L2 source as the
// daemon drives it.
#include "sextant/fake_camera/device_string.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "sextant/capture/v4l2.h"
#include "sextant/core/error.h"
#include "sextant/testing/data.h"
#include "sextant/testing/frames.h"

namespace sextant {
namespace {

using ::testing::AllOf;
using testing::FrameNumberOf;
using ::testing::HasSubstr;
using testing::NumberedFrame;
using testing::ReadFrame;
using testing::ScratchDir;

// The source on the fake that options.device describes.
std::unique_ptr<FrameSource> OpenFakeDevice(const V4l2Options& options) {
  return OpenV4l2(options,
                  std::make_unique<FakeV4l2Device>(ParseFakeV4l2DeviceString(options.device)));
}

V4l2Options SmallCamera(const std::string& device) {
  V4l2Options options;
  options.device = device;
  options.width = 64;
  options.height = 48;
  return options;
}

TEST(DeviceStringTest, OnlyFakePrefixesNameTheFake) {
  EXPECT_TRUE(IsFakeV4l2DeviceString("fake:"));
  EXPECT_TRUE(IsFakeV4l2DeviceString("fake:/data/video?paced=0"));
  EXPECT_FALSE(IsFakeV4l2DeviceString("/dev/video0"));
  EXPECT_FALSE(IsFakeV4l2DeviceString("/dev/fake:0"));
  EXPECT_THAT(
      [] { ParseFakeV4l2DeviceString("/dev/video0"); },
      ::testing::ThrowsMessage<InputError>(HasSubstr("'/dev/video0' is not a fake device")));
}

TEST(DeviceStringTest, SelectsThePattern) {
  const V4l2Options options = SmallCamera("fake:?formats=YUYV,GREY&sizes=64x48,320x240&paced=0");
  const auto source = OpenFakeDevice(options);
  EXPECT_EQ(source->Describe(), "v4l2 " + options.device + " 64x48 GREY 30 fps");
  cv::Mat gray;
  FrameStamp stamp;
  EXPECT_EQ(ReadFrame(source.get(), &gray, &stamp), ReadStatus::kFrame);
  EXPECT_EQ(cv::norm(gray, MakePatternFrameGenerator(64, 48)(0), cv::NORM_INF), 0);
}

TEST(DeviceStringTest, ReadsEveryKey) {
  const FakeV4l2Options options = ParseFakeV4l2DeviceString(
      "fake:?formats=MJPG,RGB3&sizes=32x24,64x48&max_fps=60&paced=0&padding=4&quality=50&"
      "buffers=3&unplug_at=7&unplug_ms=20&unplug_every=9&corrupt=2,5");
  ASSERT_EQ(options.formats.size(), 2u);
  EXPECT_EQ(options.formats[0].sizes, (std::vector<cv::Size>{{32, 24}, {64, 48}}));
  EXPECT_EQ(options.generator(0).size(), cv::Size(32, 24));  // the pattern at the first size
  EXPECT_DOUBLE_EQ(options.max_fps, 60);
  EXPECT_FALSE(options.paced);
  EXPECT_EQ(options.row_padding, 4);
  EXPECT_EQ(options.jpeg_quality, 50);
  EXPECT_EQ(options.max_buffers, 3);
  EXPECT_EQ(options.unplug_at_frame, 7);
  EXPECT_EQ(options.unplug_ms, 20);
  EXPECT_EQ(options.unplug_every, 9);
  EXPECT_EQ(options.corrupt_frames, (std::vector<std::uint64_t>{2, 5}));
}

TEST(DeviceStringTest, CyclesReplayFramesAndUnplugsAsScripted) {
  ScratchDir dir;
  for (int i = 0; i < 3; ++i) {
    cv::imwrite((dir / (std::to_string(i) + ".png")).string(), NumberedFrame(i));
  }
  V4l2Options options =
      SmallCamera("fake:" + dir.path().string() + "?formats=GREY&paced=0&unplug_at=5&unplug_ms=50");
  options.reopen_min_ms = 10;
  const auto source = OpenFakeDevice(options);
  cv::Mat gray;
  FrameStamp stamp;
  std::vector<int> numbers;
  for (int i = 0; i < 5; ++i) {
    ASSERT_EQ(ReadFrame(source.get(), &gray, &stamp), ReadStatus::kFrame);
    numbers.push_back(FrameNumberOf(gray));
  }
  EXPECT_EQ(numbers, (std::vector<int>{0, 1, 2, 0, 1}));
  EXPECT_EQ(source->Read(&gray, &stamp), ReadStatus::kDeviceLost);
  ASSERT_EQ(ReadFrame(source.get(), &gray, &stamp), ReadStatus::kFrame);
  EXPECT_EQ(FrameNumberOf(gray), 2);  // frame 5 of the cycle
  EXPECT_EQ(source->counters().reopens, 1u);
}

TEST(DeviceStringTest, ErrorsNameTheBadKey) {
  const auto error_of = [](const std::string& device) {
    try {
      ParseFakeV4l2DeviceString(device);
    } catch (const InputError& error) {
      return std::string(error.what());
    }
    return std::string("(no InputError)");
  };
  EXPECT_THAT(
      error_of("fake:?bogus=1"),
      AllOf(HasSubstr("device 'fake:?bogus=1': key 'bogus': unknown key"), HasSubstr("unplug_at")));
  EXPECT_THAT(error_of("fake:?unplug_at=soon"),
              HasSubstr("key 'unplug_at': expected an integer in [0, "));
  EXPECT_THAT(error_of("fake:?formats=NV12"), HasSubstr("key 'formats': unknown format 'NV12'"));
  EXPECT_THAT(error_of("fake:?formats="), HasSubstr("key 'formats': unknown format ''"));
  EXPECT_THAT(error_of("fake:?sizes=64by48"), HasSubstr("key 'sizes': expected WxH"));
  EXPECT_THAT(error_of("fake:?paced"), HasSubstr("key 'paced': has no value"));
  EXPECT_THAT(error_of("fake:?max_fps=fast"), HasSubstr("key 'max_fps': expected a number"));
  EXPECT_THAT(error_of("fake:/no/such/folder"),
              HasSubstr("/no/such/folder: replay path not found"));
  // What the options' own Check finds comes with the device and the field.
  EXPECT_THAT(error_of("fake:?sizes=63x48"),
              AllOf(HasSubstr("device 'fake:?sizes=63x48': fake.formats: size 63x48"),
                    HasSubstr("width must be even")));
  EXPECT_THAT(error_of("fake:?max_fps=5000"), HasSubstr("fake.max_fps must be in [1, 1000]"));
}

// The fake cycling the shared scene: what the daemon's end-to-end tests will run on.
TEST(DeviceStringTest, FakeCameraOnTheSharedScene) {
  const std::filesystem::path data = testing::DataDir();
  ASSERT_FALSE(data.empty());
  const std::filesystem::path images = data / "strecha_fountain_P11_quarter" / "images";
  V4l2Options options;
  options.device = "fake:" + images.string() + "?formats=MJPEG&paced=0";
  options.width = 768;
  options.height = 512;
  const auto source = OpenFakeDevice(options);
  cv::Mat gray;
  FrameStamp stamp;
  ASSERT_EQ(ReadFrame(source.get(), &gray, &stamp), ReadStatus::kFrame);
  const cv::Mat first = cv::imread((images / "0000.jpg").string(), cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(first.empty());
  EXPECT_LT(cv::norm(gray, first, cv::NORM_L1) / static_cast<double>(gray.total()), 3.0);
}

}  // namespace
}  // namespace sextant
