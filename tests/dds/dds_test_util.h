// Helpers of the DDS tests: the shipped profiles, sample poses, waiting, /dev/shm checks and
// subprocesses.
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <functional>
#include <mutex>
#include <string>
#include <vector>

#include "sextant/dds/samples.h"
#include "sextant/dds/subscriber.h"

#include "sextant/testing/dev_shm.h"

namespace sextant::dds::testing {

// config/dds/<name> of the source tree.
std::filesystem::path ConfigFile(const std::string& name);
inline std::filesystem::path LoopbackProfile() { return ConfigFile("sextant-loopback.xml"); }

// A pose sample whose every field depends on `frame`, so a mix-up shows.
PoseSample MakePose(std::uint64_t frame);
// A status sample with every field set, none to its default.
StatusSample MakeStatus();

// Polls `done` every 2 ms until it holds or `timeout` passes; returns its last value.
bool WaitFor(const std::function<bool()>& done, std::chrono::milliseconds timeout);

// Collects what a Subscriber hands over, from Fast DDS's threads.
class Inbox {
 public:
  PoseCallback PoseSink();
  StatusCallback StatusSink();
  std::vector<ReceivedPose> poses() const;
  std::vector<std::pair<std::string, StatusSample>> statuses() const;
  std::size_t pose_count() const;
  // Waits until at least n poses (statuses) arrived.
  bool WaitForPoses(std::size_t n, std::chrono::milliseconds timeout) const;
  bool WaitForStatuses(std::size_t n, std::chrono::milliseconds timeout) const;

 private:
  mutable std::mutex mutex_;
  mutable std::condition_variable arrived_;
  std::vector<ReceivedPose> poses_;
  std::vector<std::pair<std::string, StatusSample>> statuses_;
};

using sextant::testing::DevShmFilesOfProcess;
// /dev/shm/fastrtps_port<N> files for the ports of `domain` (the RTPS port mapping gives each
// domain 250 ports from 7400 + 250 * domain).
std::vector<std::string> DevShmPortFilesOfDomain(int domain);

// A child process with its stdout read line by line; killed (SIGKILL) if still running when
// the object dies.
class Child {
 public:
  // `env`: extra NAME=value entries on top of this process's environment.
  Child(const std::vector<std::string>& argv, const std::vector<std::string>& env = {});
  ~Child();
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  int pid() const { return pid_; }
  // The next stdout line (without '\n'); false at end of output or timeout.
  bool ReadLine(std::string* line, std::chrono::milliseconds timeout);
  // Waits for the exit; the exit code, 128 + signal, or -1 on timeout.
  int Wait(std::chrono::milliseconds timeout);
  void Signal(int signal);
  std::string ReadAllStderr();  // after Wait

 private:
  int pid_ = -1;
  int stdout_fd_ = -1;
  int stderr_fd_ = -1;
  std::string buffer_;
  bool exited_ = false;
  int status_ = 0;
};

}  // namespace sextant::dds::testing
