#include "stall_hook.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdlib>
#include <optional>
#include <sstream>
#include <string>
#include <thread>

#include "sextant/core/error.h"

namespace sextant::daemon {

std::function<void(Stage, const Frame&)> StallHookFromEnvironment() {
  const char* value = std::getenv("SEXTANT_TEST_STALL");
  if (value == nullptr || *value == 0) return {};
  std::string stage_name;
  std::uint64_t frame = 0;
  int ms = 0;
  std::istringstream in(value);
  std::getline(in, stage_name, ':');
  char colon = 0;
  if (!(in >> frame >> colon >> ms) || colon != ':' || ms < 0) {
    throw InputError(fmt::format("SEXTANT_TEST_STALL: expected STAGE:FRAME:MS, got '{}'", value));
  }
  std::optional<Stage> stage;
  for (int i = 0; i < kNumStages; ++i) {
    if (StageName(static_cast<Stage>(i)) == stage_name) stage = static_cast<Stage>(i);
  }
  if (!stage) throw InputError("SEXTANT_TEST_STALL: no stage named '" + stage_name + "'");
  spdlog::warn("test hook: the {} stage will stall for {} ms at frame {}", stage_name, ms, frame);
  return [stage = *stage, frame, ms](Stage s, const Frame& f) {
    if (s == stage && f.number == frame) {
      std::this_thread::sleep_for(std::chrono::milliseconds(ms));
    }
  };
}

}  // namespace sextant::daemon
