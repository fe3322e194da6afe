#include "sextant/capture/replay.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <functional>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <thread>
#include <vector>

#include "sextant/core/error.h"
#include "sextant/testing/data.h"
#include "sextant/testing/errors.h"
#include "sextant/testing/frames.h"
#include "sextant/testing/images.h"

namespace sextant {
namespace {

using testing::FrameNumberOf;
using ::testing::HasSubstr;
using testing::NumberedFrame;
using testing::ScratchDir;

std::unique_ptr<FrameSource> Open(const std::filesystem::path& path,
                                  ReplayPacing pacing = ReplayPacing::kAsFastAsPossible,
                                  bool loop = false, bool preload = false) {
  ReplayOptions options;
  options.path = path;
  options.pacing = pacing;
  options.loop = loop;
  options.preload = preload;
  return OpenReplay(options);
}

// What the pacing bounds allow beyond the schedule, measured on this machine now rather than
// fixed: the slowest read of the same frames unpaced, and the worst lateness of a few short
// sleeps. A loaded machine widens the bounds instead of failing them; an idle one keeps them
// tight.
struct MeasuredSlack {
  double read_ms = 0;     // the slowest Read of the frames when not paced
  double wake_up_ms = 0;  // the worst oversleep of a 2 ms sleep
  double Allowed() const { return 5 + 2 * (read_ms + wake_up_ms); }
};

MeasuredSlack MeasureSlack(const std::filesystem::path& path) {
  MeasuredSlack slack;
  const auto source = Open(path);
  cv::Mat gray;
  FrameStamp stamp;
  for (;;) {
    const auto before = std::chrono::steady_clock::now();
    const ReadStatus status = source->Read(&gray, &stamp);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - before)
            .count();
    if (status == ReadStatus::kEndOfStream) break;
    slack.read_ms = std::max(slack.read_ms, ms);
  }
  for (int i = 0; i < 20; ++i) {
    const auto before = std::chrono::steady_clock::now();
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - before)
            .count();
    slack.wake_up_ms = std::max(slack.wake_up_ms, ms - 2);
  }
  return slack;
}

struct Delivery {
  std::vector<ReadStatus> statuses;
  std::vector<int> numbers;  // FrameNumberOf each delivered frame
  std::vector<FrameStamp> stamps;
};

// Reads until the end of the stream (or max_reads), recording what came.
Delivery ReadAll(FrameSource* source, int max_reads = 1000) {
  Delivery delivery;
  cv::Mat gray;
  FrameStamp stamp;
  for (int i = 0; i < max_reads; ++i) {
    const ReadStatus status = source->Read(&gray, &stamp);
    delivery.statuses.push_back(status);
    if (status == ReadStatus::kEndOfStream) break;
    if (status != ReadStatus::kFrame) continue;
    EXPECT_EQ(gray.type(), CV_8UC1);
    EXPECT_EQ(gray.cols, source->width());
    EXPECT_EQ(gray.rows, source->height());
    delivery.numbers.push_back(FrameNumberOf(gray));
    delivery.stamps.push_back(stamp);
  }
  return delivery;
}

using testing::InputErrorOf;

TEST(ReplayTest, FolderIsReadInNameOrder) {
  ScratchDir dir;
  for (const int i : {3, 1, 0, 2}) {
    cv::imwrite((dir / ("frame" + std::to_string(i) + ".png")).string(), NumberedFrame(i));
  }
  testing::WriteBytes(dir / "notes.txt", {'h', 'i'});             // not an image
  cv::imwrite((dir / ".hidden.png").string(), NumberedFrame(9));  // hidden
  std::filesystem::create_directory(dir / "sub.png");             // a folder
  const auto source = Open(dir.path());
  EXPECT_EQ(source->width(), 64);
  EXPECT_EQ(source->height(), 48);
  EXPECT_THAT(source->Describe(), HasSubstr("replay folder"));
  EXPECT_THAT(source->Describe(), HasSubstr("4 frames"));
  const Delivery delivery = ReadAll(source.get());
  EXPECT_EQ(delivery.numbers, (std::vector<int>{0, 1, 2, 3}));
  ASSERT_EQ(delivery.stamps.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(delivery.stamps[i].sequence, i);
    EXPECT_DOUBLE_EQ(delivery.stamps[i].source_time_s, static_cast<double>(i) / 30.0);
  }
  EXPECT_EQ(delivery.statuses.back(), ReadStatus::kEndOfStream);
  EXPECT_EQ(source->state(), SourceState::kEnded);
  cv::Mat gray;
  FrameStamp stamp;
  EXPECT_EQ(source->Read(&gray, &stamp), ReadStatus::kEndOfStream);  // and stays there
  EXPECT_EQ(source->counters().frames, 4u);
  EXPECT_EQ(source->last_error(), "");
}

TEST(ReplayTest, FramesArePixelExactAndColourBecomesGrey) {
  ScratchDir dir;
  cv::Mat colour(48, 64, CV_8UC3);
  cv::randu(colour, 0, 256);
  cv::imwrite((dir / "0.png").string(), NumberedFrame(4));
  cv::imwrite((dir / "1.ppm").string(), colour);
  cv::imwrite((dir / "2.bmp").string(), NumberedFrame(5));
  const auto source = Open(dir.path());
  cv::Mat gray, expected;
  FrameStamp stamp;
  ASSERT_EQ(source->Read(&gray, &stamp), ReadStatus::kFrame);
  EXPECT_EQ(cv::norm(gray, NumberedFrame(4), cv::NORM_INF), 0);
  ASSERT_EQ(source->Read(&gray, &stamp), ReadStatus::kFrame);
  cv::cvtColor(colour, expected, cv::COLOR_BGR2GRAY);
  EXPECT_EQ(cv::norm(gray, expected, cv::NORM_INF), 0);
  ASSERT_EQ(source->Read(&gray, &stamp), ReadStatus::kFrame);
  EXPECT_EQ(cv::norm(gray, NumberedFrame(5), cv::NORM_INF), 0);
}

// JPEG goes through turbojpeg; the grey it gives must be what the map builder's
// imread(IMREAD_GRAYSCALE) gives, so maps and queries see the same pixels.
TEST(ReplayTest, JpegGreyEqualsImreadGrayscale) {
  ScratchDir dir;
  cv::Mat colour(96, 128, CV_8UC3);
  cv::randu(colour, 0, 256);
  cv::GaussianBlur(colour, colour, cv::Size(0, 0), 1.5);
  const std::string path = (dir / "colour.jpg").string();
  cv::imwrite(path, colour, {cv::IMWRITE_JPEG_QUALITY, 92});
  const auto source = Open(path);
  cv::Mat gray;
  FrameStamp stamp;
  ASSERT_EQ(source->Read(&gray, &stamp), ReadStatus::kFrame);
  const cv::Mat reference = cv::imread(path, cv::IMREAD_GRAYSCALE);
  EXPECT_EQ(cv::norm(gray, reference, cv::NORM_INF), 0);
}

TEST(ReplayTest, ListWithTimestampsAndComments) {
  ScratchDir dir;
  std::filesystem::create_directory(dir / "rgb");
  for (int i = 0; i < 4; ++i) {
    cv::imwrite((dir / "rgb" / (std::to_string(i) + ".png")).string(), NumberedFrame(i));
  }
  // TUM's header, a blank line, CRLF, and an order that is not the names' order.
  testing::WriteBytes(dir / "rgb.txt", {});
  {
    std::ofstream list(dir / "rgb.txt");
    list << "# color images\n# file: 'rgbd_dataset_freiburg1_xyz.bag'\n# timestamp filename\n"
         << "1305031102.175304 rgb/2.png\r\n\n"
         << "1305031102.211214 rgb/0.png\n"
         << "  # an indented comment\n"
         << "1305031102.243211 rgb/3.png\n"
         << "1305031102.275326 rgb/1.png\n";
  }
  const auto source = Open(dir / "rgb.txt", ReplayPacing::kRecorded);
  EXPECT_THAT(source->Describe(), HasSubstr("replay list"));
  // 3 intervals over 0.100022 s: ~29.99 fps.
  EXPECT_NEAR(source->nominal_fps(), 3 / 0.100022, 1e-3);
  const Delivery delivery = ReadAll(source.get());
  EXPECT_EQ(delivery.numbers, (std::vector<int>{2, 0, 3, 1}));
  ASSERT_EQ(delivery.stamps.size(), 4u);
  const double times[] = {1305031102.175304, 1305031102.211214, 1305031102.243211,
                          1305031102.275326};
  for (int i = 0; i < 4; ++i) {
    EXPECT_DOUBLE_EQ(delivery.stamps[i].source_time_s, times[i]);
    // Recorded pacing: due at start + (t_i - t_0).
    const double offset_s = static_cast<double>(delivery.stamps[i].capture_monotonic_ns -
                                                delivery.stamps[0].capture_monotonic_ns) *
                            1e-9;
    EXPECT_NEAR(offset_s, times[i] - times[0], 1e-6);
  }
}

TEST(ReplayTest, MalformedListLinesNameFileAndLine) {
  ScratchDir dir;
  const auto write_list = [&](const std::string& text) {
    std::ofstream(dir / "rgb.txt") << text;
    return dir / "rgb.txt";
  };
  const std::string list = (dir / "rgb.txt").string();
  EXPECT_THAT(InputErrorOf([&] { Open(write_list("# header\n1.0 a.png\nabc b.png\n")); }),
              HasSubstr(list + ":3: expected a timestamp"));
  EXPECT_THAT(InputErrorOf([&] { Open(write_list("1.0 a.png\n2.0\n")); }),
              HasSubstr(list + ":2: expected an image file name"));
  EXPECT_THAT(InputErrorOf([&] { Open(write_list("1.0 a.png extra\n")); }),
              HasSubstr(list + ":1: unexpected 'extra'"));
  EXPECT_THAT(InputErrorOf([&] { Open(write_list("2.0 a.png\n1.0 b.png\n")); }),
              HasSubstr(list + ":2: timestamp 1 is before"));
  EXPECT_THAT(InputErrorOf([&] { Open(write_list("# only comments\n")); }),
              HasSubstr(list + ": the list has no frames"));
  // Well-formed, but no entry can be read: refused at open, not later.
  EXPECT_THAT(InputErrorOf([&] { Open(write_list("1.0 missing.png\n")); }),
              HasSubstr("none of the 1 images"));
}

TEST(ReplayTest, BadPathsAreRefusedAtOpen) {
  ScratchDir dir;
  EXPECT_THAT(InputErrorOf([&] { Open(dir / "nowhere"); }),
              HasSubstr((dir / "nowhere").string() + ": replay path not found"));
  std::filesystem::create_directory(dir / "empty");
  testing::WriteBytes(dir / "empty" / "readme.md", {'x'});
  EXPECT_THAT(InputErrorOf([&] { Open(dir / "empty"); }), HasSubstr("the folder has no images"));
  testing::WriteBytes(dir / "junk.avi", std::vector<std::uint8_t>(1000, 7));
  EXPECT_THAT(InputErrorOf([&] { Open(dir / "junk.avi"); }),
              HasSubstr((dir / "junk.avi").string() + ": cannot open as a video"));
  ReplayOptions options;
  EXPECT_THAT(InputErrorOf([&] { OpenReplay(options); }), HasSubstr("path is empty"));
  options.path = dir.path();
  options.fps = 0;
  EXPECT_THAT(InputErrorOf([&] { OpenReplay(options); }), HasSubstr("fps must be in"));
  options.fps = 30;
  options.width = 64;
  EXPECT_THAT(InputErrorOf([&] { OpenReplay(options); }), HasSubstr("width and height must"));
}

TEST(ReplayTest, FixedRatePacingHoldsWithoutDrift) {
  ScratchDir dir;
  for (int i = 0; i < 20; ++i) {
    cv::imwrite((dir / (std::to_string(100 + i) + ".png")).string(), NumberedFrame(i));
  }
  ReplayOptions options;
  options.path = dir.path();
  options.pacing = ReplayPacing::kFixedRate;
  options.fps = 50;
  const MeasuredSlack slack = MeasureSlack(dir.path());
  const auto source = OpenReplay(options);
  EXPECT_DOUBLE_EQ(source->nominal_fps(), 50);
  cv::Mat gray;
  FrameStamp stamp;
  std::vector<FrameStamp> stamps;
  std::vector<std::int64_t> delivered_ns;
  const auto now_ns = [] {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(
               std::chrono::steady_clock::now().time_since_epoch())
        .count();
  };
  const std::int64_t start_ns = now_ns();
  for (;;) {
    const ReadStatus status = source->Read(&gray, &stamp);
    if (status == ReadStatus::kEndOfStream) break;
    ASSERT_EQ(status, ReadStatus::kFrame);
    delivered_ns.push_back(now_ns());
    stamps.push_back(stamp);
  }
  const double total_s = static_cast<double>(now_ns() - start_ns) * 1e-9;
  ASSERT_EQ(stamps.size(), 20u);
  // Frame 19 is due at 19/50 s: not sooner.
  EXPECT_GT(total_s, 0.38 - 0.5e-3);
  std::vector<double> lateness_ms;
  for (std::size_t i = 0; i < stamps.size(); ++i) {
    // Stamps are the due times: exactly i / 50 s apart, whatever the sleeps did.
    EXPECT_NEAR(
        static_cast<double>(stamps[i].capture_monotonic_ns - stamps[0].capture_monotonic_ns),
        static_cast<double>(i) * 20e6, 1.0);
    // Delivered not before the due time (how late: below).
    lateness_ms.push_back(static_cast<double>(delivered_ns[i] - stamps[i].capture_monotonic_ns) *
                          1e-6);
    EXPECT_GT(lateness_ms[i], -0.5) << "frame " << i;
    // Realtime and monotonic stamps are the same instant (offset of the clocks now).
    const auto offset_now_ns =
        static_cast<double>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                std::chrono::system_clock::now().time_since_epoch())
                                .count() -
                            now_ns());
    EXPECT_NEAR(static_cast<double>(stamps[i].capture_realtime_ns - stamps[i].capture_monotonic_ns),
                offset_now_ns, 5e6);
  }
  // Later than due only by what this machine needs now. A thread preempted by a neighbour on a
  // shared machine (or qemu's) makes one frame late, anywhere in the run; pacing that drifted
  // (each sleep measured from the last delivery) would make every later frame late. So a late
  // frame must be alone, its neighbours on time, and there are at most two of them.
  const std::string measured = "allowed " + std::to_string(slack.Allowed()) +
                               " ms from the slowest read " + std::to_string(slack.read_ms) +
                               " ms and wake-up " + std::to_string(slack.wake_up_ms) + " ms";
  int late = 0;
  for (std::size_t i = 0; i < lateness_ms.size(); ++i) {
    if (lateness_ms[i] < slack.Allowed()) continue;
    ++late;
    if (i > 0) {
      EXPECT_LT(lateness_ms[i - 1], slack.Allowed())
          << "frames " << i - 1 << " and " << i << " both late, by " << lateness_ms[i - 1]
          << " and " << lateness_ms[i] << " ms; " << measured;
    }
  }
  EXPECT_LE(late, 2) << measured;
}

TEST(ReplayTest, SlowRateReturnsNoFrameWithinTheWaitLimit) {
  ScratchDir dir;
  cv::imwrite((dir / "0.png").string(), NumberedFrame(0));
  cv::imwrite((dir / "1.png").string(), NumberedFrame(1));
  ReplayOptions options;
  options.path = dir.path();
  options.pacing = ReplayPacing::kFixedRate;
  options.fps = 4;  // frame 1 is due 250 ms after frame 0
  const MeasuredSlack slack = MeasureSlack(dir.path());
  const auto source = OpenReplay(options);
  cv::Mat gray;
  FrameStamp stamp;
  ASSERT_EQ(source->Read(&gray, &stamp), ReadStatus::kFrame);
  const auto before = std::chrono::steady_clock::now();
  EXPECT_EQ(source->Read(&gray, &stamp), ReadStatus::kNoFrame);
  const double waited_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - before).count();
  // The wait limit is 100 ms.
  EXPECT_GT(waited_ms, 95);
  EXPECT_LT(waited_ms, 100 + slack.Allowed());
  int no_frames = 1;
  ReadStatus status = ReadStatus::kNoFrame;
  while ((status = source->Read(&gray, &stamp)) == ReadStatus::kNoFrame) ++no_frames;
  EXPECT_EQ(status, ReadStatus::kFrame);
  EXPECT_EQ(no_frames, 2);  // 100 + 100 ms of the 250
  EXPECT_EQ(FrameNumberOf(gray), 1);
}

TEST(ReplayTest, AsFastAsPossibleDoesNotWait) {
  ScratchDir dir;
  for (int i = 0; i < 20; ++i) {
    cv::imwrite((dir / (std::to_string(10 + i) + ".png")).string(), NumberedFrame(i));
  }
  ReplayOptions options;
  options.path = dir.path();
  options.pacing = ReplayPacing::kAsFastAsPossible;
  options.fps = 1;  // would take 19 s if paced
  const auto source = OpenReplay(options);
  EXPECT_EQ(source->nominal_fps(), 0);
  const auto before = std::chrono::steady_clock::now();
  const Delivery delivery = ReadAll(source.get());
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - before).count();
  EXPECT_EQ(delivery.numbers.size(), 20u);
  EXPECT_LT(seconds, 19.0 / 4) << "a quarter of the paced schedule's 19 s";
  // The recorded clock still says index / fps.
  EXPECT_DOUBLE_EQ(delivery.stamps.back().source_time_s, 19.0);
}

TEST(ReplayTest, LoopContinuesSequenceAndTimestamps) {
  ScratchDir dir;
  for (int i = 0; i < 3; ++i) {
    cv::imwrite((dir / (std::to_string(i) + ".png")).string(), NumberedFrame(i));
  }
  { std::ofstream(dir / "rgb.txt") << "10.0 0.png\n10.1 1.png\n10.2 2.png\n"; }
  ReplayOptions options;
  options.path = dir / "rgb.txt";
  options.loop = true;
  options.pacing = ReplayPacing::kFixedRate;
  options.fps = 200;
  const auto source = OpenReplay(options);
  EXPECT_THAT(source->Describe(), HasSubstr("loop"));
  const Delivery delivery = ReadAll(source.get(), 8);
  ASSERT_EQ(delivery.stamps.size(), 8u);
  EXPECT_EQ(delivery.numbers, (std::vector<int>{0, 1, 2, 0, 1, 2, 0, 1}));
  for (std::size_t i = 0; i < 8; ++i) {
    EXPECT_EQ(delivery.stamps[i].sequence, i);
    // The list's clock continues: a pass lasts its span plus one mean period (0.3 s).
    EXPECT_NEAR(delivery.stamps[i].source_time_s, 10.0 + 0.1 * static_cast<double>(i), 1e-9);
    EXPECT_NEAR(static_cast<double>(delivery.stamps[i].capture_monotonic_ns -
                                    delivery.stamps[0].capture_monotonic_ns),
                static_cast<double>(i) * 5e6, 1.0);
  }
  EXPECT_EQ(source->counters().loops, 2u);
  EXPECT_EQ(source->counters().frames, 8u);
  EXPECT_EQ(source->state(), SourceState::kStreaming);
}

TEST(ReplayTest, BadFramesAreCountedSkippedAndLoggedOnce) {
  ScratchDir dir;
  cv::imwrite((dir / "00.png").string(), NumberedFrame(0));
  testing::WriteCorruptPng(dir / "01.png", 1);
  cv::imwrite((dir / "02.png").string(), NumberedFrame(2));
  testing::WriteBytes(dir / "03.png", {});  // zero bytes
  cv::imwrite((dir / "04.jpg").string(), NumberedFrame(4), {cv::IMWRITE_JPEG_QUALITY, 95});
  testing::WriteTruncatedJpeg(dir / "05.jpg", 5);
  cv::imwrite((dir / "06.png").string(), NumberedFrame(6, 32, 24));  // another size
  cv::imwrite((dir / "07.png").string(), NumberedFrame(7));
  {
    std::ofstream list(dir / "rgb.txt");
    for (int i = 0; i < 8; ++i) {
      list << i << " 0" << i << (i == 4 || i == 5 ? ".jpg" : ".png") << "\n";
      if (i == 2) list << "2.5 gone.png\n";  // listed but missing
    }
  }
  for (const bool preload : {false, true}) {
    SCOPED_TRACE(preload ? "preloaded" : "decoded per read");
    const auto folder = Open(dir.path(), ReplayPacing::kAsFastAsPossible, false, preload);
    Delivery delivery = ReadAll(folder.get());
    EXPECT_EQ(delivery.numbers, (std::vector<int>{0, 2, 4, 7}));
    SourceCounters counters = folder->counters();
    EXPECT_EQ(counters.frames, 4u);
    EXPECT_EQ(counters.skipped_corrupt, 3u);  // garbage PNG, zero-byte file, truncated JPEG
    EXPECT_EQ(counters.skipped_size, 1u);
    EXPECT_EQ(counters.skipped_missing, 0u);
    EXPECT_EQ(std::count(delivery.statuses.begin(), delivery.statuses.end(), ReadStatus::kSkipped),
              4);
    EXPECT_THAT(folder->last_error(), HasSubstr("06.png: skipped: 32x24 instead of 64x48"));
    // Skips consume their sequence numbers: the gaps show.
    EXPECT_EQ(delivery.stamps[1].sequence, 2u);
    EXPECT_EQ(delivery.stamps[3].sequence, 7u);

    const auto list = Open(dir / "rgb.txt", ReplayPacing::kAsFastAsPossible, true, preload);
    delivery = ReadAll(list.get(), 18);  // two passes of 9 entries
    EXPECT_EQ(delivery.numbers, (std::vector<int>{0, 2, 4, 7, 0, 2, 4, 7}));
    counters = list->counters();
    EXPECT_EQ(counters.skipped_missing, 2u);  // once per pass
    EXPECT_EQ(counters.skipped_corrupt, 6u);
    EXPECT_EQ(counters.skipped_size, 2u);
    EXPECT_EQ(counters.loops, 1u);
  }
}

// sextantd's replay said "corrupt PNG data" of a 1.5 MB PNG that claims 40000 x 40000; the
// frame is skipped as before, and the warning says what is wrong with it. First in the folder,
// it is passed over when the frame size is probed.
TEST(ReplayTest, AnOversizedFrameIsSkippedWithItsSize) {
  ScratchDir dir;
  testing::WriteBytes(dir / "00.png", testing::PngClaimingSize(40000, 40000));
  cv::imwrite((dir / "01.png").string(), NumberedFrame(1));
  testing::WriteBytes(dir / "02.png", testing::PngClaimingSize(40000, 40000));
  cv::imwrite((dir / "03.png").string(), NumberedFrame(3));
  const auto folder = Open(dir.path(), ReplayPacing::kAsFastAsPossible, false, false);
  EXPECT_EQ(folder->width(), testing::kFrameWidth);
  const Delivery delivery = ReadAll(folder.get());
  EXPECT_EQ(delivery.numbers, (std::vector<int>{1, 3}));
  EXPECT_EQ(folder->counters().skipped_corrupt, 2u);
  EXPECT_THAT(folder->last_error(),
              HasSubstr("02.png: skipped: 40000 x 40000 is over the limit of 268435456 pixels"));
}

TEST(ReplayTest, ExpectedSizeSkipsOtherSizes) {
  ScratchDir dir;
  cv::imwrite((dir / "0.png").string(), NumberedFrame(0));
  cv::imwrite((dir / "1.png").string(), NumberedFrame(1, 32, 24));
  ReplayOptions options;
  options.path = dir.path();
  options.pacing = ReplayPacing::kAsFastAsPossible;
  options.width = 32;
  options.height = 24;
  const auto source = OpenReplay(options);
  const Delivery delivery = ReadAll(source.get());
  EXPECT_EQ(delivery.numbers, (std::vector<int>{1}));
  EXPECT_EQ(source->counters().skipped_size, 1u);
}

TEST(ReplayTest, LoopOverOnlyBadFramesEnds) {
  ScratchDir dir;
  cv::imwrite((dir / "0.png").string(), NumberedFrame(0));
  { std::ofstream(dir / "rgb.txt") << "0 0.png\n"; }
  ReplayOptions options;
  options.path = dir / "rgb.txt";
  options.pacing = ReplayPacing::kAsFastAsPossible;
  options.loop = true;
  const auto source = OpenReplay(options);
  std::filesystem::remove(dir / "0.png");  // gone after open
  const Delivery delivery = ReadAll(source.get(), 100);
  EXPECT_EQ(delivery.statuses,
            (std::vector<ReadStatus>{ReadStatus::kSkipped, ReadStatus::kEndOfStream}));
  EXPECT_THAT(source->last_error(), HasSubstr("no frame could be delivered in a whole pass"));
}

// An MJPEG video of NumberedFrame(0 .. count-1) at `fps`; false when it cannot be written.
bool WriteNumberedVideo(const std::string& path, double fps, int count) {
  cv::VideoWriter writer(path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps, cv::Size(64, 48),
                         true);
  if (!writer.isOpened()) return false;
  cv::Mat bgr;
  for (int i = 0; i < count; ++i) {
    cv::cvtColor(NumberedFrame(i), bgr, cv::COLOR_GRAY2BGR);
    writer.write(bgr);
  }
  return true;
}

TEST(ReplayTest, VideoFileReplaysEveryFrame) {
  ScratchDir dir;
  const std::string path = (dir / "clip.avi").string();
  ASSERT_TRUE(WriteNumberedVideo(path, 25, 15));
  for (const bool preload : {false, true}) {
    SCOPED_TRACE(preload ? "preloaded" : "decoded per read");
    auto source = Open(path, ReplayPacing::kRecorded, false, preload);
    EXPECT_DOUBLE_EQ(source->nominal_fps(), 25);
    EXPECT_EQ(source->width(), 64);
    EXPECT_EQ(source->height(), 48);
    EXPECT_THAT(source->Describe(), HasSubstr("replay video"));
    EXPECT_THAT(source->Describe(), HasSubstr("15 frames"));
    source = Open(path, ReplayPacing::kAsFastAsPossible, false, preload);
    Delivery delivery = ReadAll(source.get());
    std::vector<int> expected(15);
    std::iota(expected.begin(), expected.end(), 0);
    EXPECT_EQ(delivery.numbers, expected);
    EXPECT_DOUBLE_EQ(delivery.stamps.back().source_time_s, 14.0 / 25.0);

    source = Open(path, ReplayPacing::kAsFastAsPossible, true, preload);
    delivery = ReadAll(source.get(), 33);
    ASSERT_EQ(delivery.numbers.size(), 33u);
    EXPECT_EQ(delivery.numbers[15], 0);
    EXPECT_EQ(delivery.numbers[32], 2);
    EXPECT_EQ(delivery.stamps[32].sequence, 32u);
    EXPECT_EQ(source->counters().loops, 2u);
  }
}

// A reader that falls behind a paced replay (here: one 200 ms nap at 50 fps) passes over the
// frames it is late for, like a camera, and gets the one due now: nothing is lost from the
// count, frame numbers and sequence jump together, and lateness stays within a frame period.
TEST(ReplayTest, DropLateCatchesUpWithTheClock) {
  constexpr int kFrames = 22;  // as many as NumberedFrame tells apart
  ScratchDir dir;
  const std::string video = (dir / "clip.avi").string();
  ASSERT_TRUE(WriteNumberedVideo(video, 50, kFrames));
  std::filesystem::create_directory(dir / "folder");
  for (int i = 0; i < kFrames; ++i) {
    cv::imwrite((dir / "folder" / (std::to_string(100 + i) + ".png")).string(), NumberedFrame(i));
  }
  for (const bool is_video : {false, true}) {
    for (const bool preload : {false, true}) {
      SCOPED_TRACE(std::string(is_video ? "video" : "folder") + (preload ? ", preloaded" : ""));
      ReplayOptions options;
      options.path = is_video ? std::filesystem::path(video) : dir / "folder";
      options.pacing = ReplayPacing::kFixedRate;
      options.fps = 50;
      options.preload = preload;
      options.drop_late = true;
      const MeasuredSlack slack = MeasureSlack(options.path);
      const auto source = OpenReplay(options);
      cv::Mat gray;
      FrameStamp stamp;
      std::vector<int> numbers;
      std::vector<std::uint64_t> sequences;
      double lateness_after_nap_ms = -1;
      for (;;) {
        const ReadStatus status = source->Read(&gray, &stamp);
        if (status == ReadStatus::kEndOfStream) break;
        if (status == ReadStatus::kNoFrame) continue;
        ASSERT_EQ(status, ReadStatus::kFrame);
        if (numbers.size() == 5) {
          const auto now = std::chrono::steady_clock::now().time_since_epoch();
          lateness_after_nap_ms = static_cast<double>(std::chrono::nanoseconds(now).count() -
                                                      stamp.capture_monotonic_ns) *
                                  1e-6;
        }
        numbers.push_back(FrameNumberOf(gray));
        sequences.push_back(stamp.sequence);
        if (numbers.size() == 5) std::this_thread::sleep_for(std::chrono::milliseconds(200));
      }
      const SourceCounters counters = source->counters();
      // 200 ms at 20 ms a frame: about 9 passed over (fewer if this machine was slow anyway).
      EXPECT_GE(counters.skipped_late, 5u);
      EXPECT_EQ(numbers.size() + counters.skipped_late, static_cast<std::size_t>(kFrames));
      EXPECT_EQ(counters.frames, numbers.size());
      for (std::size_t i = 0; i < numbers.size(); ++i) {
        EXPECT_EQ(static_cast<std::uint64_t>(numbers[i]), sequences[i]) << "frame " << i;
        if (i > 0) {
          EXPECT_GT(numbers[i], numbers[i - 1]);
        }
      }
      EXPECT_GT(numbers[5] - numbers[4], 5) << "the frame after the nap is the one due now";
      EXPECT_LT(lateness_after_nap_ms, 20.0 + slack.Allowed())
          << "within a period, and what reading and waking take here now";
    }
  }
}

TEST(ReplayTest, ReplaysTheSharedScene) {
  const std::filesystem::path data = testing::DataDir();
  ASSERT_FALSE(data.empty());
  const auto source = Open(data / "strecha_fountain_P11_quarter" / "images");
  EXPECT_EQ(source->width(), 768);
  EXPECT_EQ(source->height(), 512);
  cv::Mat gray;
  FrameStamp stamp;
  int frames = 0;
  ReadStatus status;
  while ((status = source->Read(&gray, &stamp)) != ReadStatus::kEndOfStream) {
    ASSERT_EQ(status, ReadStatus::kFrame);
    ++frames;
  }
  EXPECT_EQ(frames, 11);
}

TEST(ReplayTest, ParsesPacingNames) {
  ReplayPacing pacing = ReplayPacing::kRecorded;
  EXPECT_TRUE(ParseReplayPacing("max", &pacing));
  EXPECT_EQ(pacing, ReplayPacing::kAsFastAsPossible);
  EXPECT_FALSE(ParseReplayPacing("fast", &pacing));  // one word for it: the configuration's
  EXPECT_TRUE(ParseReplayPacing("fixed", &pacing));
  EXPECT_EQ(pacing, ReplayPacing::kFixedRate);
  EXPECT_FALSE(ParseReplayPacing("slow", &pacing));
  for (const ReplayPacing p :
       {ReplayPacing::kRecorded, ReplayPacing::kFixedRate, ReplayPacing::kAsFastAsPossible}) {
    EXPECT_TRUE(ParseReplayPacing(ReplayPacingName(p), &pacing));
    EXPECT_EQ(pacing, p);
  }
}

}  // namespace
}  // namespace sextant
