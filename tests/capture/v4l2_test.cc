#include "sextant/capture/v4l2.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <linux/videodev2.h>

#include <atomic>
#include <chrono>
#include <functional>
#include <thread>
#include <vector>

#include "sextant/core/error.h"
#include "sextant/fake_camera/fake_v4l2_device.h"
#include "sextant/testing/frames.h"

namespace sextant {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using testing::ReadFrame;

constexpr int kWidth = 64, kHeight = 48;

FakeV4l2Options FakeOptions(std::vector<std::uint32_t> fourccs,
                            std::vector<cv::Size> sizes = {{kWidth, kHeight}}) {
  FakeV4l2Options options;
  options.generator = MakePatternFrameGenerator(kWidth, kHeight);
  options.paced = false;
  for (const std::uint32_t fourcc : fourccs) options.formats.push_back({fourcc, sizes});
  return options;
}

V4l2Options CameraOptions() {
  V4l2Options options;
  options.device = "/dev/fake-video";
  options.width = kWidth;
  options.height = kHeight;
  return options;
}

// The source with the fake it owns (the pointer stays valid while the source lives).
struct Camera {
  std::unique_ptr<FrameSource> source;
  FakeV4l2Device* fake = nullptr;
};

Camera OpenFake(const FakeV4l2Options& fake_options, const V4l2Options& options = CameraOptions()) {
  auto device = std::make_unique<FakeV4l2Device>(fake_options);
  Camera camera;
  camera.fake = device.get();
  camera.source = OpenV4l2(options, std::move(device));
  return camera;
}

std::string OpenError(const FakeV4l2Options& fake_options,
                      const V4l2Options& options = CameraOptions()) {
  try {
    OpenFake(fake_options, options);
  } catch (const InputError& error) {
    return error.what();
  }
  return "(no InputError)";
}

TEST(V4l2FormatTest, PrefersGrey) {
  const Camera camera =
      OpenFake(FakeOptions({V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_MJPEG, V4L2_PIX_FMT_GREY}));
  EXPECT_EQ(camera.fake->stats().pixel_format, V4L2_PIX_FMT_GREY);
  EXPECT_EQ(camera.source->Describe(), "v4l2 /dev/fake-video 64x48 GREY 30 fps");
  EXPECT_EQ(camera.source->width(), kWidth);
  EXPECT_EQ(camera.source->height(), kHeight);
}

TEST(V4l2FormatTest, FallsBackToYuyvThenMjpeg) {
  EXPECT_EQ(
      OpenFake(FakeOptions({V4L2_PIX_FMT_MJPEG, V4L2_PIX_FMT_YUYV})).fake->stats().pixel_format,
      V4L2_PIX_FMT_YUYV);
  EXPECT_EQ(
      OpenFake(FakeOptions({V4L2_PIX_FMT_RGB24, V4L2_PIX_FMT_MJPEG})).fake->stats().pixel_format,
      V4L2_PIX_FMT_MJPEG);
}

TEST(V4l2FormatTest, FallsBackWhenThePreferredFormatLacksTheSize) {
  FakeV4l2Options fake = FakeOptions({V4L2_PIX_FMT_YUYV});
  fake.formats.insert(fake.formats.begin(), {V4L2_PIX_FMT_GREY, {{320, 240}}});
  EXPECT_EQ(OpenFake(fake).fake->stats().pixel_format, V4L2_PIX_FMT_YUYV);
}

TEST(V4l2FormatTest, HonoursAnExplicitFormat) {
  V4l2Options options = CameraOptions();
  options.format = V4l2PixelFormat::kMjpeg;
  EXPECT_EQ(OpenFake(FakeOptions({V4L2_PIX_FMT_GREY, V4L2_PIX_FMT_MJPEG}), options)
                .fake->stats()
                .pixel_format,
            V4L2_PIX_FMT_MJPEG);
  options.format = V4l2PixelFormat::kGrey;
  EXPECT_THAT(OpenError(FakeOptions({V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_MJPEG}), options),
              HasSubstr("V4L2 device /dev/fake-video: does not offer the format GREY; it offers "
                        "YUYV, MJPG"));
}

TEST(V4l2FormatTest, RefusesADeviceWithoutAReadableFormat) {
  EXPECT_EQ(OpenError(FakeOptions({V4L2_PIX_FMT_RGB24})),
            "V4L2 device /dev/fake-video: offers none of the formats Sextant reads (GREY, YUYV, "
            "MJPEG); it offers RGB3");
}

TEST(V4l2FormatTest, RefusesASizeTheDriverAdjusted) {
  EXPECT_THAT(OpenError(FakeOptions({V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_MJPEG}, {{320, 240}})),
              AllOf(HasSubstr("V4L2 device /dev/fake-video: no offered format gives 64x48"),
                    HasSubstr("YUYV: the driver adjusted the requested 64x48 to 320x240"),
                    HasSubstr("MJPG: the driver adjusted the requested 64x48 to 320x240")));
}

TEST(V4l2FormatTest, OpenFailuresNameTheDeviceAndTheErrno) {
  V4l2Options options = CameraOptions();
  options.device = "/dev/sextant-no-such-camera";
  try {
    OpenV4l2(options);
    FAIL() << "expected InputError";
  } catch (const InputError& error) {
    EXPECT_STREQ(error.what(),
                 "V4L2 device /dev/sextant-no-such-camera: cannot open: No such file or directory");
  }
  auto fake = std::make_unique<FakeV4l2Device>(FakeOptions({V4L2_PIX_FMT_GREY}));
  fake->Unplug();
  EXPECT_THROW(
      {
        try {
          OpenV4l2(CameraOptions(), std::move(fake));
        } catch (const InputError& error) {
          EXPECT_THAT(error.what(), HasSubstr("cannot open: No such file or directory"));
          throw;
        }
      },
      InputError);
}

TEST(V4l2FormatTest, OptionsAreChecked) {
  V4l2Options options = CameraOptions();
  options.buffers = 1;
  EXPECT_THROW(
      {
        try {
          options.Check();
        } catch (const InputError& error) {
          EXPECT_THAT(error.what(), HasSubstr("buffers must be"));
          throw;
        }
      },
      InputError);
  options = CameraOptions();
  options.reopen_max_ms = options.reopen_min_ms - 1;
  EXPECT_THROW(options.Check(), InputError);
  V4l2PixelFormat format = V4l2PixelFormat::kAuto;
  EXPECT_TRUE(ParseV4l2PixelFormat("yuyv", &format));
  EXPECT_EQ(format, V4l2PixelFormat::kYuyv);
  EXPECT_FALSE(ParseV4l2PixelFormat("RGB3", &format));
}

// Many frames through 4 buffers: every buffer goes back, sequence and stamps as the driver gave.
TEST(V4l2StreamTest, DequeueRequeueCycle) {
  const Camera camera = OpenFake(FakeOptions({V4L2_PIX_FMT_GREY}));
  const FakeV4l2Stats& stats = camera.fake->stats();
  ASSERT_EQ(stats.buffers, 4);
  EXPECT_EQ(stats.mapped, 4);
  EXPECT_EQ(stats.qbuf, 4u);
  cv::Mat gray;
  FrameStamp stamp;
  std::int64_t previous_ns = 0;
  for (std::uint64_t i = 0; i < 300; ++i) {
    ASSERT_EQ(ReadFrame(camera.source.get(), &gray, &stamp), ReadStatus::kFrame);
    EXPECT_EQ(stamp.sequence, i);
    EXPECT_EQ(stamp.capture_monotonic_ns, stats.last_timestamp_ns);
    EXPECT_GE(stamp.capture_monotonic_ns, previous_ns);
    previous_ns = stamp.capture_monotonic_ns;
    EXPECT_DOUBLE_EQ(stamp.source_time_s, static_cast<double>(stamp.capture_monotonic_ns) * 1e-9);
    // Back in the driver: nothing held by the reader between calls.
    EXPECT_EQ(stats.queued + stats.done, stats.buffers);
    EXPECT_EQ(stats.qbuf, stats.dqbuf + 4);
  }
  EXPECT_EQ(stats.dqbuf, 300u);
  EXPECT_EQ(stats.frames_dropped, 0u);
  EXPECT_EQ(camera.source->counters().frames, 300u);
  const auto offset_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                             std::chrono::system_clock::now().time_since_epoch())
                             .count() -
                         std::chrono::duration_cast<std::chrono::nanoseconds>(
                             std::chrono::steady_clock::now().time_since_epoch())
                             .count();
  EXPECT_NEAR(static_cast<double>(stamp.capture_realtime_ns - stamp.capture_monotonic_ns),
              static_cast<double>(offset_ns), 5e6);
}

// A fake camera that can run at up to 200 fps in real time, opened at `fps`.
Camera OpenPacedFake(std::uint32_t fourcc, double fps) {
  FakeV4l2Options fake = FakeOptions({fourcc});
  fake.paced = true;
  fake.max_fps = 200;
  V4l2Options options = CameraOptions();
  options.fps = fps;
  return OpenFake(fake, options);
}

TEST(V4l2StreamTest, PacedAtTheNegotiatedRate) {
  const Camera camera = OpenPacedFake(V4L2_PIX_FMT_YUYV, 100);
  EXPECT_DOUBLE_EQ(camera.source->nominal_fps(), 100);
  cv::Mat gray;
  FrameStamp stamp, first;
  const auto before = std::chrono::steady_clock::now();
  ASSERT_EQ(ReadFrame(camera.source.get(), &gray, &first), ReadStatus::kFrame);
  std::uint64_t last = first.sequence;
  for (int i = 1; i < 30; ++i) {
    ASSERT_EQ(ReadFrame(camera.source.get(), &gray, &stamp), ReadStatus::kFrame);
    // A reader slowed down (qemu, a loaded machine) loses frames as with a real camera, so the
    // sequence may skip; the driver's stamps (microseconds) stay 10 ms per sequence number.
    EXPECT_GT(stamp.sequence, last);
    last = stamp.sequence;
    EXPECT_NEAR(static_cast<double>(stamp.capture_monotonic_ns - first.capture_monotonic_ns),
                static_cast<double>(stamp.sequence - first.sequence) * 10e6, 1e3);
  }
  // Frames come no faster than the rate, and not much slower. The first frame may have waited in
  // one of the ring's 4 buffers before the clock started; the reader is at most those buffers
  // behind the camera at the end, plus scheduling slack.
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - before).count();
  const double camera_seconds = static_cast<double>(last - first.sequence) * 0.01;
  EXPECT_GE(last - first.sequence, 29u);
  EXPECT_GT(seconds, camera_seconds - 0.04);
  EXPECT_LT(seconds, camera_seconds + 0.15);
}

TEST(V4l2StreamTest, ALateReaderLosesFramesLikeARealCamera) {
  const Camera camera = OpenPacedFake(V4L2_PIX_FMT_GREY, 200);
  cv::Mat gray;
  FrameStamp stamp;
  ASSERT_EQ(ReadFrame(camera.source.get(), &gray, &stamp), ReadStatus::kFrame);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));  // ~20 frames at 200 fps
  std::uint64_t last = stamp.sequence;
  bool gap = false;
  for (int i = 0; i < 8; ++i) {
    ASSERT_EQ(ReadFrame(camera.source.get(), &gray, &stamp), ReadStatus::kFrame);
    EXPECT_GT(stamp.sequence, last);
    gap = gap || stamp.sequence > last + 1;
    last = stamp.sequence;
  }
  EXPECT_TRUE(gap);
  EXPECT_GT(camera.fake->stats().frames_dropped, 5u);
}

class V4l2ConversionTest : public ::testing::TestWithParam<std::uint32_t> {};

TEST_P(V4l2ConversionTest, MatchesTheGeneratorsImage) {
  FakeV4l2Options fake = FakeOptions({GetParam()});
  fake.row_padding = 6;  // bytesperline > width: the reader must follow it
  const FrameGenerator generator = fake.generator;
  const Camera camera = OpenFake(fake);
  if (GetParam() != V4L2_PIX_FMT_MJPEG) {
    EXPECT_EQ(camera.fake->stats().bytesperline,
              kWidth * (GetParam() == V4L2_PIX_FMT_YUYV ? 2 : 1) + 6);
  }
  cv::Mat gray;
  FrameStamp stamp;
  for (int i = 0; i < 20; ++i) {
    ASSERT_EQ(ReadFrame(camera.source.get(), &gray, &stamp), ReadStatus::kFrame);
    const cv::Mat expected = generator(camera.fake->stats().last_frame_number);
    ASSERT_EQ(gray.size(), expected.size());
    if (GetParam() == V4L2_PIX_FMT_MJPEG) {
      EXPECT_LT(cv::norm(gray, expected, cv::NORM_L1) / static_cast<double>(gray.total()), 2.0);
      EXPECT_LT(cv::norm(gray, expected, cv::NORM_INF), 40);
    } else {
      EXPECT_EQ(cv::norm(gray, expected, cv::NORM_INF), 0);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Formats, V4l2ConversionTest,
                         ::testing::Values(V4L2_PIX_FMT_GREY, V4L2_PIX_FMT_YUYV,
                                           V4L2_PIX_FMT_MJPEG),
                         [](const ::testing::TestParamInfo<std::uint32_t>& param_info) {
                           return param_info.param == V4L2_PIX_FMT_GREY   ? std::string("Grey")
                                  : param_info.param == V4L2_PIX_FMT_YUYV ? std::string("Yuyv")
                                                                          : std::string("Mjpeg");
                         });

TEST(V4l2StreamTest, CorruptFramesAreCountedSkippedAndRequeued) {
  for (const std::uint32_t fourcc : {V4L2_PIX_FMT_MJPEG, V4L2_PIX_FMT_YUYV}) {
    SCOPED_TRACE(fourcc == V4L2_PIX_FMT_MJPEG ? "MJPEG" : "YUYV");
    FakeV4l2Options fake = FakeOptions({fourcc});
    fake.corrupt_frames = {3, 7, 8};
    const Camera camera = OpenFake(fake);
    cv::Mat gray;
    FrameStamp stamp;
    std::vector<std::uint64_t> sequences;
    int skipped = 0;
    while (sequences.size() < 10) {
      const ReadStatus status = ReadFrame(camera.source.get(), &gray, &stamp);
      ASSERT_TRUE(status == ReadStatus::kFrame || status == ReadStatus::kSkipped);
      if (status == ReadStatus::kSkipped) ++skipped;
      if (status == ReadStatus::kFrame) sequences.push_back(stamp.sequence);
    }
    EXPECT_EQ(skipped, 3);
    EXPECT_EQ(sequences, (std::vector<std::uint64_t>{0, 1, 2, 4, 5, 6, 9, 10, 11, 12}));
    const SourceCounters counters = camera.source->counters();
    EXPECT_EQ(counters.skipped_corrupt, 3u);
    EXPECT_EQ(counters.frames, 10u);
    const FakeV4l2Stats& stats = camera.fake->stats();
    EXPECT_EQ(stats.queued + stats.done, stats.buffers);
    EXPECT_EQ(stats.qbuf, stats.dqbuf + 4);
    EXPECT_THAT(camera.source->last_error(), HasSubstr("skipped frame 3"));
  }
}

// unplug_every (the soak's camera): unplugged at frame 5, then every 10 frames, back each time.
// A YUYV fake camera unplugged at frame `at` for `ms` (again every `every` frames, if not 0),
// opened with reopen gaps from reopen_min_ms to reopen_max_ms.
Camera OpenUnplugging(int at, int ms, int every, int reopen_min_ms, int reopen_max_ms) {
  FakeV4l2Options fake = FakeOptions({V4L2_PIX_FMT_YUYV});
  fake.unplug_at_frame = at;
  fake.unplug_ms = ms;
  fake.unplug_every = every;
  V4l2Options options = CameraOptions();
  options.reopen_min_ms = reopen_min_ms;
  options.reopen_max_ms = reopen_max_ms;
  return OpenFake(fake, options);
}

TEST(V4l2ReopenTest, UnplugsAgainEveryNFrames) {
  const Camera camera = OpenUnplugging(5, 30, 10, 5, 20);
  cv::Mat gray;
  FrameStamp stamp;
  int frames = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (camera.source->counters().device_lost < 3 || frames < 26) {
    ASSERT_LT(std::chrono::steady_clock::now(), deadline)
        << frames << " frames, " << camera.source->counters().device_lost << " losses";
    frames += camera.source->Read(&gray, &stamp) == ReadStatus::kFrame;
  }
  // Frames 0-4, 5-14 and 15-24 between the first three losses.
  EXPECT_GE(camera.source->counters().reopens, 2u);
  EXPECT_GE(camera.fake->stats().closes, 3u);
}

// Unplugged at frame 10 for 400 ms: lost once, reopened with growing gaps, then frames again.
TEST(V4l2ReopenTest, UnplugMidStreamThenReturn) {
  const Camera camera = OpenUnplugging(10, 400, 0, 20, 80);
  FrameSource& source = *camera.source;
  cv::Mat gray;
  FrameStamp stamp;
  for (std::uint64_t i = 0; i < 10; ++i) {
    ASSERT_EQ(ReadFrame(&source, &gray, &stamp), ReadStatus::kFrame);
    EXPECT_EQ(stamp.sequence, i);
  }
  const auto lost_at = std::chrono::steady_clock::now();
  ASSERT_EQ(source.Read(&gray, &stamp), ReadStatus::kDeviceLost);
  EXPECT_EQ(source.state(), SourceState::kReopening);
  EXPECT_EQ(source.counters().device_lost, 1u);
  EXPECT_THAT(source.last_error(), HasSubstr("No such device; reopening"));
  EXPECT_EQ(camera.fake->stats().mapped, 0);  // unmapped on loss
  EXPECT_EQ(camera.fake->stats().closes, 1u);

  std::vector<double> attempt_ms;  // since the loss
  double longest_read_ms = 0;
  ReadStatus status = ReadStatus::kNoFrame;
  for (int i = 0; i < 200 && status != ReadStatus::kFrame; ++i) {
    const auto before = std::chrono::steady_clock::now();
    const std::uint64_t attempts = source.counters().reopen_attempts;
    status = source.Read(&gray, &stamp);
    const auto after = std::chrono::steady_clock::now();
    longest_read_ms = std::max(longest_read_ms,
                               std::chrono::duration<double, std::milli>(after - before).count());
    if (status != ReadStatus::kFrame) {
      EXPECT_EQ(status, ReadStatus::kNoFrame);
    }
    if (source.counters().reopen_attempts > attempts) {
      attempt_ms.push_back(std::chrono::duration<double, std::milli>(after - lost_at).count());
    }
  }
  ASSERT_EQ(status, ReadStatus::kFrame);
  EXPECT_LT(longest_read_ms, 150);
  // Attempts near 20, 60, 140, 220, 300, 380 and the one that works at ~460 ms.
  ASSERT_GE(attempt_ms.size(), 5u);
  EXPECT_GT(attempt_ms[0], 15);
  std::vector<double> gaps;
  for (std::size_t i = 1; i < attempt_ms.size(); ++i) {
    gaps.push_back(attempt_ms[i] - attempt_ms[i - 1]);
  }
  EXPECT_GT(gaps[0], 30);  // 40
  EXPECT_GT(gaps[1], 65);  // 80
  EXPECT_GT(gaps[1], gaps[0]);
  for (const double gap : gaps) EXPECT_LT(gap, 140);  // capped at 80
  EXPECT_GT(attempt_ms.back(), 390);

  const SourceCounters counters = source.counters();
  EXPECT_EQ(counters.reopens, 1u);
  EXPECT_EQ(counters.reopen_attempts, attempt_ms.size());
  EXPECT_EQ(counters.device_lost, 1u);
  EXPECT_EQ(source.state(), SourceState::kStreaming);
  EXPECT_EQ(stamp.sequence, 10u);  // continues after the last frame before the loss
  EXPECT_EQ(camera.fake->stats().last_frame_number, 10u);
  EXPECT_EQ(camera.fake->stats().failed_opens, attempt_ms.size() - 1);
  EXPECT_EQ(camera.fake->stats().mapped, camera.fake->stats().buffers);
  for (std::uint64_t i = 11; i < 30; ++i) {
    ASSERT_EQ(ReadFrame(&source, &gray, &stamp), ReadStatus::kFrame);
    EXPECT_EQ(stamp.sequence, i);
  }
  EXPECT_EQ(source.counters().frames, 30u);
}

// A test thread pulls the plug while the reader blocks in poll; Replug brings it back.
TEST(V4l2ReopenTest, UnplugFromAnotherThreadAndReplug) {
  FakeV4l2Options fake = FakeOptions({V4L2_PIX_FMT_GREY});
  fake.paced = true;
  V4l2Options options = CameraOptions();
  options.reopen_min_ms = 10;
  options.reopen_max_ms = 40;
  const Camera camera = OpenFake(fake, options);
  cv::Mat gray;
  FrameStamp stamp;
  ASSERT_EQ(ReadFrame(camera.source.get(), &gray, &stamp), ReadStatus::kFrame);
  std::atomic<bool> stop{false};
  std::uint64_t observed_frames = 0;
  std::thread status_reader([&] {  // counters and state from another thread
    while (!stop.load()) {
      observed_frames = std::max(observed_frames, camera.source->counters().frames);
      (void)camera.source->state();
      (void)camera.source->last_error();
    }
  });
  std::thread unplugger([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(80));
    camera.fake->Unplug();
  });
  ReadStatus status = ReadStatus::kFrame;
  for (int i = 0; i < 100 && status != ReadStatus::kDeviceLost; ++i) {
    status = camera.source->Read(&gray, &stamp);
  }
  unplugger.join();
  ASSERT_EQ(status, ReadStatus::kDeviceLost);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(camera.source->Read(&gray, &stamp), ReadStatus::kNoFrame);
  EXPECT_EQ(camera.source->state(), SourceState::kReopening);
  EXPECT_GE(camera.source->counters().reopen_attempts, 2u);
  EXPECT_EQ(camera.source->counters().reopens, 0u);
  camera.fake->Replug();
  EXPECT_EQ(ReadFrame(camera.source.get(), &gray, &stamp), ReadStatus::kFrame);
  EXPECT_EQ(camera.source->counters().reopens, 1u);
  stop.store(true);
  status_reader.join();
  EXPECT_GE(observed_frames, 1u);
}

}  // namespace
}  // namespace sextant
