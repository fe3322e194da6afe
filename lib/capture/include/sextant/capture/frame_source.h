// Where the daemon's frames come from: file replay (replay.h) or a V4L2 camera (v4l2.h), behind
// one pull interface. Read() is the per-frame path: it never throws and, once *gray has the
// source's size, never allocates; problems come back as statuses and counters.
#pragma once

#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <string>

namespace sextant {

enum class ReadStatus : std::uint8_t {
  kFrame,        // *gray and *stamp hold a new frame
  kSkipped,      // a corrupt, missing, zero-byte or wrongly sized frame was skipped (counted)
  kNoFrame,      // nothing within the wait limit (about 100 ms at most); call again
  kDeviceLost,   // the camera is gone (returned once per loss); later calls reopen it with
                 // backoff and return kNoFrame while state() is kReopening
  kEndOfStream,  // replay finished (no loop); every later call returns it again
};
const char* ReadStatusName(ReadStatus status);

struct FrameStamp {
  std::uint64_t sequence = 0;             // frame index from the source (V4L2 sequence, replay
                                          // index); increases, gaps mean dropped or skipped
  std::int64_t capture_monotonic_ns = 0;  // CLOCK_MONOTONIC: V4L2 buffer timestamp, or when the
                                          // replay clock made the frame due
  std::int64_t capture_realtime_ns = 0;   // the same instant on CLOCK_REALTIME (message stamps)
  double source_time_s = 0;  // replay: recorded timestamp (rgb.txt, index/fps); V4L2: the
                             // monotonic stamp in seconds
};

struct SourceCounters {  // monotone totals since open
  std::uint64_t frames = 0, skipped_corrupt = 0, skipped_missing = 0, skipped_size = 0;
  std::uint64_t skipped_late = 0;  // replay frames passed over to catch up (drop_late)
  std::uint64_t device_lost = 0, reopen_attempts = 0, reopens = 0, loops = 0;
};

enum class SourceState : std::uint8_t { kStreaming, kReopening, kEnded };
const char* SourceStateName(SourceState state);

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  // Fills `gray` (CV_8UC1, width() x height()). When *gray already has that size and type its
  // buffer is reused: no allocation (except inside image decoders for file replay, unless
  // preloaded). Never throws; never blocks much longer than ~100 ms, so the caller can check a
  // stop flag between calls. Thread: one caller thread.
  virtual ReadStatus Read(cv::Mat* gray, FrameStamp* stamp) = 0;
  virtual int width() const = 0;
  virtual int height() const = 0;
  virtual double nominal_fps() const = 0;    // 0 when unknown / as fast as possible
  virtual std::string Describe() const = 0;  // e.g. "v4l2 /dev/video0 640x480 YUYV 30 fps"
  // Safe to call from any thread while Read runs (atomics inside):
  virtual SourceCounters counters() const = 0;
  virtual SourceState state() const = 0;
  // The latest problem, for the status topic; empty when none (locks a mutex: not per frame).
  virtual std::string last_error() const = 0;
};

}  // namespace sextant
