// A child process for end-to-end tests: spawned with its output in a log file, signalled,
// waited for with a timeout.
#pragma once

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "sextant/core/child_process.h"
#include "sextant/testing/data.h"

namespace sextant::testing {

class Process {
 public:
  Process(const std::vector<std::string>& args, const std::filesystem::path& log) : log_(log) {
    ChildOptions options;
    options.output_file = log;
    options.errors_with_output = true;
    int error = 0;
    pid_ = SpawnChild(args, options, &error).value_or(-1);
  }
  ~Process() {
    if (running()) {
      kill(pid_, SIGKILL);
      Wait(std::chrono::seconds(5));
    }
  }
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;

  bool started() const { return pid_ > 0; }
  pid_t pid() const { return pid_; }
  bool running() const { return pid_ > 0 && !status_; }
  void Signal(int signal) const {
    if (running()) kill(pid_, signal);
  }
  // The exit code (128 + signal when killed), or nothing at the timeout.
  std::optional<int> Wait(std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (!status_) {
      int status = 0;
      const pid_t done = waitpid(pid_, &status, WNOHANG);
      if (done == pid_) {
        status_ = ExitCodeOf(status);
        break;
      }
      if (std::chrono::steady_clock::now() > deadline) {
        if (hang_report_.empty()) hang_report_ = Backtraces();
        return std::nullopt;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return status_;
  }
  std::string Log() const { return sextant::testing::ReadFile(log_) + hang_report_; }

 private:
  // Every thread's stack of a child that did not exit in time, so that a hang in CI says where
  // it is (gdb is installed by scripts/test; without it, the report says so).
  std::string Backtraces() const {
    const std::string command = "DEBUGINFOD_URLS= timeout 60 gdb -p " + std::to_string(pid_) +
                                " -batch -nx -ex 'thread apply all bt' 2>&1 </dev/null";
    std::string report = "\n--- the process did not exit in time; its threads:\n";
    FILE* pipe = popen(command.c_str(), "r");
    if (pipe == nullptr) return report + "(could not run gdb)\n";
    char buffer[4096];
    std::size_t n = 0;
    while ((n = fread(buffer, 1, sizeof buffer, pipe)) > 0) report.append(buffer, n);
    pclose(pipe);
    return report;
  }

  std::filesystem::path log_;
  pid_t pid_ = -1;
  std::optional<int> status_;
  std::string hang_report_;
};

}  // namespace sextant::testing
