#include "stop_guard.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdlib>
#include <optional>
#include <string>

#include "sextant/core/clock.h"

namespace sextant::daemon {

StopGuard::StopGuard(std::vector<std::pair<std::string, const Pipeline*>> pipelines, int timeout_ms)
    : pipelines_(std::move(pipelines)), timeout_ms_(timeout_ms), thread_([this] { Watch(); }) {}

StopGuard::~StopGuard() {
  {
    std::lock_guard lock(mutex_);
    done_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

void StopGuard::Step(const char* step, bool pipelines_gone) {
  std::lock_guard lock(mutex_);
  step_ = step;
  if (pipelines_gone) pipelines_.clear();
}

void StopGuard::Watch() {
  std::unique_lock lock(mutex_);
  const auto timeout = std::chrono::milliseconds(timeout_ms_);
  if (wake_.wait_for(lock, timeout, [this] { return done_; })) return;
  std::string detail;
  for (const auto& [camera, pipeline] : pipelines_) {
    if (pipeline == nullptr) continue;
    std::string stalled;
    if (const std::optional<Stage> stage = pipeline->Stalled(MonotonicNs())) {
      stalled = fmt::format("stalled: {}; ", StageName(*stage));
    }
    std::string running;
    for (Stage stage : pipeline->Unfinished()) {
      running += fmt::format("{}{}", running.empty() ? "" : ", ", StageName(stage));
    }
    // One camera's as before; several, each named.
    const std::string who = pipelines_.size() > 1 ? camera + ": " : "";
    detail += (detail.empty() ? " (" : "; ") + who + stalled + "threads still running: " + running;
  }
  if (!detail.empty()) detail += ")";
  spdlog::error("stop timed out after {} ms while {}{}; exiting with code 1", timeout_ms_, step_,
                detail);
  spdlog::default_logger()->flush();
  std::_Exit(1);
}

}  // namespace sextant::daemon
