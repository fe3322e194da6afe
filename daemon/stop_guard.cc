#include "stop_guard.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdlib>
#include <optional>
#include <string>

#include "sextant/core/clock.h"

namespace sextant::daemon {

StopGuard::StopGuard(const Pipeline* pipeline, int timeout_ms)
    : pipeline_(pipeline), timeout_ms_(timeout_ms), thread_([this] { Watch(); }) {}

StopGuard::~StopGuard() {
  {
    std::lock_guard lock(mutex_);
    done_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

void StopGuard::Step(const char* step, bool pipeline_gone) {
  std::lock_guard lock(mutex_);
  step_ = step;
  if (pipeline_gone) pipeline_ = nullptr;
}

void StopGuard::Watch() {
  std::unique_lock lock(mutex_);
  const auto timeout = std::chrono::milliseconds(timeout_ms_);
  if (wake_.wait_for(lock, timeout, [this] { return done_; })) return;
  std::string detail;
  if (pipeline_ != nullptr) {
    if (const std::optional<Stage> stalled = pipeline_->Stalled(MonotonicNs())) {
      detail = fmt::format("stalled: {}; ", StageName(*stalled));
    }
    std::string running;
    for (Stage stage : pipeline_->Unfinished()) {
      running += fmt::format("{}{}", running.empty() ? "" : ", ", StageName(stage));
    }
    detail = " (" + detail + "threads still running: " + running + ")";
  }
  spdlog::error("stop timed out after {} ms while {}{}; exiting with code 1", timeout_ms_, step_,
                detail);
  spdlog::default_logger()->flush();
  std::_Exit(1);
}

}  // namespace sextant::daemon
