// Shared by the capture sources: the counters and state other threads read, the clocks, and
// the pixel conversions of the per-frame path.
#pragma once

#include <time.h>

#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <mutex>
#include <opencv2/core/mat.hpp>
#include <string>

#include "sextant/capture/frame_source.h"
#include "sextant/core/clock.h"
#include "sextant/image/gray.h"

namespace sextant::internal {

using sextant::ClockNs;  // sextant/core/clock.h
using sextant::MonotonicNs;
using sextant::RealtimeFromMonotonic;
using sextant::SleepUntilMonotonic;

constexpr std::int64_t kMaxWaitNs = 100'000'000;  // the longest a Read may block

// Counters, state and last error of a source: written by the reader thread, read by any.
class SourceStatus {
 public:
  std::atomic<std::uint64_t> frames{0}, skipped_corrupt{0}, skipped_missing{0}, skipped_size{0};
  std::atomic<std::uint64_t> skipped_late{0};
  std::atomic<std::uint64_t> device_lost{0}, reopen_attempts{0}, reopens{0}, loops{0};

  static void Bump(std::atomic<std::uint64_t>& counter) {
    counter.fetch_add(1, std::memory_order_relaxed);
  }
  SourceCounters Snapshot() const {
    SourceCounters c;
    c.frames = frames.load(std::memory_order_relaxed);
    c.skipped_corrupt = skipped_corrupt.load(std::memory_order_relaxed);
    c.skipped_missing = skipped_missing.load(std::memory_order_relaxed);
    c.skipped_size = skipped_size.load(std::memory_order_relaxed);
    c.skipped_late = skipped_late.load(std::memory_order_relaxed);
    c.device_lost = device_lost.load(std::memory_order_relaxed);
    c.reopen_attempts = reopen_attempts.load(std::memory_order_relaxed);
    c.reopens = reopens.load(std::memory_order_relaxed);
    c.loops = loops.load(std::memory_order_relaxed);
    return c;
  }
  void set_state(SourceState state) { state_.store(state, std::memory_order_release); }
  SourceState state() const { return state_.load(std::memory_order_acquire); }
  // Only on events (skips, losses), never per frame in steady state.
  void SetError(std::string message) {
    std::lock_guard<std::mutex> lock(mutex_);
    error_.swap(message);
  }
  std::string error() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return error_;
  }
  // What the source is (device, size, format, rate): set at open and on each reopen by the
  // reader thread, read by the status reporter (TSan found the unguarded version).
  void SetDescription(std::string text) {
    std::lock_guard<std::mutex> lock(mutex_);
    description_.swap(text);
  }
  std::string description() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return description_;
  }

 private:
  std::atomic<SourceState> state_{SourceState::kStreaming};
  mutable std::mutex mutex_;
  std::string error_;
  std::string description_;
};

// Grey rows `bytesperline` apart into *gray (already width x height CV_8UC1).
inline void GreyFromGrey(const std::uint8_t* src, std::size_t bytesperline, cv::Mat* gray) {
  const auto width = static_cast<std::size_t>(gray->cols);
  for (int y = 0; y < gray->rows; ++y) {
    std::memcpy(gray->ptr<std::uint8_t>(y), src + static_cast<std::size_t>(y) * bytesperline,
                width);
  }
}

// The Y bytes of YUYV (Y0 U Y1 V) rows `bytesperline` apart into *gray.
inline void GreyFromYuyv(const std::uint8_t* src, std::size_t bytesperline, cv::Mat* gray) {
  const int width = gray->cols;
  for (int y = 0; y < gray->rows; ++y) {
    const std::uint8_t* row = src + static_cast<std::size_t>(y) * bytesperline;
    std::uint8_t* out = gray->ptr<std::uint8_t>(y);
    for (int x = 0; x < width; ++x) out[x] = row[2 * x];
  }
}

using sextant::EnsureGray;  // sextant/image/gray.h

}  // namespace sextant::internal
