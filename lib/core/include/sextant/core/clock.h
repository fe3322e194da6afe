// The clocks of the per-frame path: one monotonic clock for every stage's timing and the
// capture stamps, and the realtime instant of a monotonic one for message stamps.
#pragma once

#include <time.h>

#include <cerrno>
#include <cstdint>

namespace sextant {

inline std::int64_t ClockNs(clockid_t clock) {
  timespec ts{};
  clock_gettime(clock, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// CLOCK_MONOTONIC (what std::chrono::steady_clock reads on Linux, and V4L2 buffer stamps use).
inline std::int64_t MonotonicNs() { return ClockNs(CLOCK_MONOTONIC); }

// CLOCK_REALTIME: the stamps of messages (ROS header stamps, MCAP log times).
inline std::int64_t RealtimeNs() { return ClockNs(CLOCK_REALTIME); }

// The same instant on CLOCK_REALTIME, through the clocks' current offset.
inline std::int64_t RealtimeFromMonotonic(std::int64_t monotonic_ns) {
  const std::int64_t realtime = ClockNs(CLOCK_REALTIME);
  const std::int64_t monotonic = ClockNs(CLOCK_MONOTONIC);
  return monotonic_ns + (realtime - monotonic);
}

// Absolute sleep, so that repeated waits do not accumulate error.
inline void SleepUntilMonotonic(std::int64_t deadline_ns) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(deadline_ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(deadline_ns % 1'000'000'000);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

}  // namespace sextant
