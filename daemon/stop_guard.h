// Bounds sextantd's stop: if it still waits after the timeout (a stage stuck in a driver or in
// DDS), says on what and ends the process with exit code 1 instead of holding systemd until
// TimeoutStopSec. A plain thread and a condition variable: this is the way out, not the hot
// path.
#pragma once

#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "sextant/pipeline/pipeline.h"

namespace sextant::daemon {

class StopGuard {
 public:
  // `pipelines` (each camera's, named) are asked which stages still run when the time is up.
  StopGuard(std::vector<std::pair<std::string, const Pipeline*>> pipelines, int timeout_ms);
  ~StopGuard();
  StopGuard(const StopGuard&) = delete;
  StopGuard& operator=(const StopGuard&) = delete;
  // What the stop does now, for the message. `pipelines_gone`: the pipelines are about to be
  // deleted, so they are no longer asked.
  void Step(const char* step, bool pipelines_gone = false);

 private:
  void Watch();

  std::vector<std::pair<std::string, const Pipeline*>> pipelines_;
  const int timeout_ms_;
  std::mutex mutex_;
  std::condition_variable wake_;
  const char* step_ = "stopping";
  bool done_ = false;
  std::thread thread_;  // last: starts once the members above exist
};

}  // namespace sextant::daemon
