// The daemon's source factory: a "fake:" device is the fake camera, anything else a device
// node, and a bad fake device string is reported under the field that holds it.
#include "source.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

#include "sextant/core/error.h"
#include "sextant/testing/frames.h"

namespace sextant::daemon {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

CameraConfig CameraWith(const std::string& device) {
  CameraConfig config;
  config.source = SourceType::kV4l2;
  config.v4l2.device = device;
  config.v4l2.width = 64;
  config.v4l2.height = 48;
  return config;
}

TEST(SourceTest, FakeDevicesOpenTheFakeCamera) {
  const CameraConfig config = CameraWith("fake:?formats=GREY&sizes=64x48&paced=0");
  const auto source = OpenSource(config, DropPolicy::kNewestWins);
  EXPECT_EQ(source->Describe(), "v4l2 " + config.v4l2.device + " 64x48 GREY 30 fps");
  cv::Mat gray;
  FrameStamp stamp;
  EXPECT_EQ(testing::ReadFrame(source.get(), &gray, &stamp), ReadStatus::kFrame);
  EXPECT_EQ(gray.size(), cv::Size(64, 48));
}

TEST(SourceTest, ABadFakeDeviceNamesTheField) {
  EXPECT_THAT([] { OpenSource(CameraWith("fake:?bogus=1"), DropPolicy::kNewestWins); },
              ThrowsMessage<InputError>(
                  HasSubstr("source.v4l2.device: device 'fake:?bogus=1': key 'bogus': unknown")));
  EXPECT_THAT([] { OpenSource(CameraWith("fake:?sizes=63x48"), DropPolicy::kNewestWins); },
              ThrowsMessage<InputError>(HasSubstr("source.v4l2.device: device 'fake:?sizes=63x48': "
                                                  "fake.formats: size 63x48")));
}

TEST(SourceTest, OtherDevicesAreDeviceNodes) {
  EXPECT_THAT(
      [] { OpenSource(CameraWith("/dev/sextant-no-such-camera"), DropPolicy::kNewestWins); },
      ThrowsMessage<InputError>(
          "V4L2 device /dev/sextant-no-such-camera: cannot open: No such file or directory"));
}

}  // namespace
}  // namespace sextant::daemon
