// The fake camera at the ioctl level, as a driver: what capture code relies on it to do.
#include "sextant/fake_camera/fake_v4l2_device.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <linux/videodev2.h>

#include <cerrno>
#include <cstring>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "sextant/core/error.h"

namespace sextant {
namespace {

using ::testing::HasSubstr;

constexpr int kWidth = 64, kHeight = 48;

FakeV4l2Options Options(std::uint32_t fourcc, std::vector<cv::Size> sizes = {{kWidth, kHeight}}) {
  FakeV4l2Options options;
  options.generator = MakePatternFrameGenerator(kWidth, kHeight);
  options.paced = false;
  options.formats = {{fourcc, std::move(sizes)}};
  return options;
}

std::string CheckError(const FakeV4l2Options& options) {
  try {
    FakeV4l2Device device(options);
  } catch (const InputError& error) {
    return error.what();
  }
  return "(no InputError)";
}

v4l2_format Format(std::uint32_t fourcc, int width, int height) {
  v4l2_format format{};
  format.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  format.fmt.pix.pixelformat = fourcc;
  format.fmt.pix.width = static_cast<std::uint32_t>(width);
  format.fmt.pix.height = static_cast<std::uint32_t>(height);
  return format;
}

v4l2_buffer MmapBuffer(std::uint32_t index = 0) {
  v4l2_buffer buffer{};
  buffer.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  buffer.memory = V4L2_MEMORY_MMAP;
  buffer.index = index;
  return buffer;
}

TEST(FakeV4l2DeviceTest, OptionsNameTheBadField) {
  FakeV4l2Options options = Options(V4L2_PIX_FMT_GREY);
  options.generator = nullptr;
  EXPECT_EQ(CheckError(options), "fake.generator is not set");
  options = Options(V4L2_PIX_FMT_NV12);
  EXPECT_THAT(CheckError(options), HasSubstr("fake.formats: unsupported fourcc"));
  options = Options(V4L2_PIX_FMT_GREY, {{63, 48}});
  EXPECT_THAT(CheckError(options), HasSubstr("fake.formats: size 63x48"));
  options = Options(V4L2_PIX_FMT_GREY);
  options.max_fps = 0;
  EXPECT_EQ(CheckError(options), "fake.max_fps must be in [1, 1000], got 0");
  options = Options(V4L2_PIX_FMT_GREY);
  options.max_buffers = 1;
  EXPECT_EQ(CheckError(options), "fake.max_buffers must be in [2, 32], got 1");
  EXPECT_EQ(CheckError(Options(V4L2_PIX_FMT_GREY)), "(no InputError)");
}

// Like UVC: a size becomes the nearest offered one, an unknown format the default one.
TEST(FakeV4l2DeviceTest, SetFormatPicksTheNearestOffer) {
  FakeV4l2Options options = Options(V4L2_PIX_FMT_YUYV, {{kWidth, kHeight}, {320, 240}});
  options.row_padding = 6;
  FakeV4l2Device device(options);
  ASSERT_EQ(device.Open("/dev/fake"), 0);
  v4l2_format format = Format(V4L2_PIX_FMT_YUYV, 300, 200);
  ASSERT_EQ(device.Ioctl(VIDIOC_S_FMT, &format), 0);
  EXPECT_EQ(format.fmt.pix.width, 320u);
  EXPECT_EQ(format.fmt.pix.height, 240u);
  EXPECT_EQ(format.fmt.pix.bytesperline, 320u * 2 + 6);
  EXPECT_EQ(format.fmt.pix.sizeimage, (320u * 2 + 6) * 240);
  EXPECT_EQ(device.stats().width, 320);
  format = Format(V4L2_PIX_FMT_NV12, kWidth, kHeight);
  ASSERT_EQ(device.Ioctl(VIDIOC_TRY_FMT, &format), 0);
  EXPECT_EQ(format.fmt.pix.pixelformat, V4L2_PIX_FMT_YUYV);
  EXPECT_EQ(device.stats().width, 320);  // TRY_FMT changes nothing
  v4l2_fmtdesc description{};
  description.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  ASSERT_EQ(device.Ioctl(VIDIOC_ENUM_FMT, &description), 0);
  EXPECT_STREQ(reinterpret_cast<const char*>(description.description), "YUYV 4:2:2");
  description.index = 1;
  EXPECT_EQ(device.Ioctl(VIDIOC_ENUM_FMT, &description), EINVAL);
}

// Unpaced: a queued buffer is filled when dequeued, in the format, frame by frame; a corrupt
// frame is flagged.
TEST(FakeV4l2DeviceTest, QueuedBuffersComeBackFilled) {
  FakeV4l2Options options = Options(V4L2_PIX_FMT_GREY);
  options.corrupt_frames = {1};
  FakeV4l2Device device(options);
  ASSERT_EQ(device.Open("/dev/fake"), 0);
  v4l2_requestbuffers request{};
  request.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  request.memory = V4L2_MEMORY_MMAP;
  request.count = 1;
  ASSERT_EQ(device.Ioctl(VIDIOC_REQBUFS, &request), 0);
  EXPECT_EQ(request.count, 2u);  // at least 2
  v4l2_buffer buffer = MmapBuffer();
  ASSERT_EQ(device.Ioctl(VIDIOC_QUERYBUF, &buffer), 0);
  void* memory = nullptr;
  ASSERT_EQ(device.Mmap(buffer.length, buffer.m.offset, &memory), 0);
  ASSERT_EQ(device.Ioctl(VIDIOC_QBUF, &buffer), 0);
  EXPECT_EQ(device.Ioctl(VIDIOC_QBUF, &buffer), EINVAL);   // queued twice
  EXPECT_EQ(device.Ioctl(VIDIOC_DQBUF, &buffer), EINVAL);  // not streaming
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  ASSERT_EQ(device.Ioctl(VIDIOC_STREAMON, &type), 0);
  const FrameGenerator pattern = MakePatternFrameGenerator(kWidth, kHeight);
  for (std::uint32_t frame = 0; frame < 3; ++frame) {
    SCOPED_TRACE(frame);
    ASSERT_EQ(device.Ioctl(VIDIOC_DQBUF, &buffer), 0);
    EXPECT_EQ(buffer.sequence, frame);
    EXPECT_EQ(buffer.bytesused, static_cast<std::uint32_t>(kWidth * kHeight));
    EXPECT_EQ((buffer.flags & V4L2_BUF_FLAG_ERROR) != 0, frame == 1);
    const cv::Mat image(kHeight, kWidth, CV_8UC1, memory);
    EXPECT_EQ(cv::norm(image, pattern(frame), cv::NORM_INF), 0);
    EXPECT_EQ(device.Ioctl(VIDIOC_DQBUF, &buffer), EAGAIN);  // none queued
    ASSERT_EQ(device.Ioctl(VIDIOC_QBUF, &buffer), 0);
  }
  EXPECT_EQ(device.Munmap(memory, buffer.length), 0);
  EXPECT_EQ(device.stats().mapped, 0);
}

// Unplugged, the open file is dead (ENODEV) and stays dead after a replug; opening fails
// (ENOENT) until the replug.
TEST(FakeV4l2DeviceTest, UnplugKillsTheOpenFile) {
  FakeV4l2Device device(Options(V4L2_PIX_FMT_GREY));
  ASSERT_EQ(device.Open("/dev/fake"), 0);
  EXPECT_EQ(device.Open("/dev/fake"), EBUSY);
  v4l2_capability capability{};
  ASSERT_EQ(device.Ioctl(VIDIOC_QUERYCAP, &capability), 0);
  EXPECT_STREQ(reinterpret_cast<const char*>(capability.driver), "sextant-fake");
  device.Unplug();
  EXPECT_TRUE(device.unplugged());
  EXPECT_EQ(device.Ioctl(VIDIOC_QUERYCAP, &capability), ENODEV);
  device.Replug();
  EXPECT_EQ(device.Ioctl(VIDIOC_QUERYCAP, &capability), ENODEV);
  device.Close();
  device.Unplug();
  EXPECT_EQ(device.Open("/dev/fake"), ENOENT);
  EXPECT_EQ(device.stats().failed_opens, 1u);
  device.Replug();
  ASSERT_EQ(device.Open("/dev/fake"), 0);
  EXPECT_EQ(device.Ioctl(VIDIOC_QUERYCAP, &capability), 0);
  EXPECT_EQ(device.stats().opens, 2u);
}

}  // namespace
}  // namespace sextant
