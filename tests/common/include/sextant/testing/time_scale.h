// How many times slower than native this test run is: SEXTANT_TEST_TIME_SCALE (default 1).
// scripts/cross-test sets it for the tests that run another architecture's programs under
// qemu, so that a bound meant for a real core (a replay that finishes within 60 s) is kept in
// proportion rather than dropped.
#pragma once

#include <cstdlib>

namespace sextant::testing {

inline double TimeScale() {
  const char* value = std::getenv("SEXTANT_TEST_TIME_SCALE");
  const double scale = value != nullptr ? std::atof(value) : 1.0;
  return scale >= 1 ? scale : 1.0;
}

// duration * TimeScale(), in the duration's own type.
template <typename Duration>
Duration Scaled(Duration duration) {
  return Duration(
      static_cast<typename Duration::rep>(static_cast<double>(duration.count()) * TimeScale()));
}

}  // namespace sextant::testing
