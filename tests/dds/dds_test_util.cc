#include "dds_test_util.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <ctime>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include "sextant/core/child_process.h"
#include "sextant/core/clock.h"

namespace sextant::dds::testing {

std::filesystem::path ConfigFile(const std::string& name) {
  return std::filesystem::path(SEXTANT_DDS_CONFIG_DIR) / name;
}

StatusSample MakeStatus() {
  StatusSample s;
  s.state = "tracking";
  s.stalled_stage = "locate";
  s.map_path = "/maps/rec.smap";
  s.map_id = "0123456789abcdef";
  s.pending_map_id = "fedcba9876543210";
  s.map_loading = true;
  s.source = "v4l2:/dev/video0 640x480 MJPG";
  s.message = "recorded";
  s.fps = 29.5;
  s.uptime_s = 12.25;
  s.frames_captured = 1234;
  s.poses_published = 1200;
  s.skipped_frames = 7;
  s.drops = {1, 2, 3, 4};
  return s;
}

PoseSample MakePose(std::uint64_t frame) {
  const double f = static_cast<double>(frame);
  PoseSample s;
  s.frame = frame;
  s.stamp_ns = RealtimeNs();
  s.source_time_s = 0.04 * f;
  s.world_from_cam.rotation =
      Eigen::Quaterniond(Eigen::AngleAxisd(0.01 * f + 0.1, Eigen::Vector3d(1, 2, 3).normalized()));
  s.world_from_cam.translation = {1.5 + f, -2.25 * f, 0.125};
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 6; ++c) s.covariance(r, c) = 1e-3 * (r * 6 + c + 1) + 1e-6 * f;
  }
  s.inliers = static_cast<int>(100 + frame);
  s.matches = static_cast<int>(200 + frame);
  s.keypoints = static_cast<int>(3000 + frame);
  s.rms_px = 0.5 + 0.001 * f;
  s.state = static_cast<TrackingState>(frame % 3);
  s.mode = static_cast<std::uint8_t>(frame % 2);
  s.latency = {1.25f, 20.5f, 7.75f + static_cast<float>(frame), 3.0f, 33.5f};
  return s;
}

bool WaitFor(const std::function<bool()>& done, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (!done()) {
    if (std::chrono::steady_clock::now() > end) return done();
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

PoseCallback Inbox::PoseSink() {
  return [this](const ReceivedPose& pose) {
    {
      std::lock_guard lock(mutex_);
      poses_.push_back(pose);
    }
    arrived_.notify_all();
  };
}

StatusCallback Inbox::StatusSink() {
  return [this](const std::string& camera, const StatusSample& status) {
    {
      std::lock_guard lock(mutex_);
      statuses_.emplace_back(camera, status);
    }
    arrived_.notify_all();
  };
}

std::vector<ReceivedPose> Inbox::poses() const {
  std::lock_guard lock(mutex_);
  return poses_;
}

std::vector<std::pair<std::string, StatusSample>> Inbox::statuses() const {
  std::lock_guard lock(mutex_);
  return statuses_;
}

std::size_t Inbox::pose_count() const {
  std::lock_guard lock(mutex_);
  return poses_.size();
}

bool Inbox::WaitForPoses(std::size_t n, std::chrono::milliseconds timeout) const {
  std::unique_lock lock(mutex_);
  return arrived_.wait_for(lock, timeout, [&] { return poses_.size() >= n; });
}

bool Inbox::WaitForStatuses(std::size_t n, std::chrono::milliseconds timeout) const {
  std::unique_lock lock(mutex_);
  return arrived_.wait_for(lock, timeout, [&] { return statuses_.size() >= n; });
}

std::vector<std::string> DevShmPortFilesOfDomain(int domain) {
  std::vector<std::string> found;
  const int first = 7400 + 250 * domain;
  std::error_code error;
  for (const auto& entry : std::filesystem::directory_iterator("/dev/shm", error)) {
    const std::string name = entry.path().filename().string();
    for (const std::string prefix : {"fastrtps_port", "sem.fastrtps_port"}) {
      if (!name.starts_with(prefix)) continue;
      const int port = std::atoi(name.c_str() + prefix.size());
      if (port >= first && port < first + 250) found.push_back(name);
    }
  }
  return found;
}

Child::Child(const std::vector<std::string>& argv, const std::vector<std::string>& env) {
  int out[2];
  if (pipe2(out, O_CLOEXEC) != 0) {
    ADD_FAILURE() << "pipe: " << std::strerror(errno);
    return;
  }
  char stderr_path[] = "/tmp/sextant-dds-child-XXXXXX";
  stderr_fd_ = mkstemp(stderr_path);
  unlink(stderr_path);  // the descriptor keeps it readable

  ChildOptions options;
  options.extra_env = env;
  options.output_fd = out[1];
  options.errors_fd = stderr_fd_;
  int error = 0;
  pid_ = SpawnChild(argv, options, &error).value_or(-1);
  close(out[1]);
  stdout_fd_ = out[0];
  if (pid_ < 0) {
    ADD_FAILURE() << "cannot start " << argv[0] << ": " << std::strerror(error);
    pid_ = -1;
  }
}

Child::~Child() {
  if (pid_ > 0 && !exited_) {
    kill(pid_, SIGKILL);
    waitpid(pid_, &status_, 0);
  }
  if (stdout_fd_ >= 0) close(stdout_fd_);
  if (stderr_fd_ >= 0) close(stderr_fd_);
}

bool Child::ReadLine(std::string* line, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (true) {
    const std::size_t newline = buffer_.find('\n');
    if (newline != std::string::npos) {
      *line = buffer_.substr(0, newline);
      buffer_.erase(0, newline + 1);
      return true;
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        end - std::chrono::steady_clock::now());
    if (left.count() <= 0 || stdout_fd_ < 0) return false;
    pollfd p{stdout_fd_, POLLIN, 0};
    if (poll(&p, 1, static_cast<int>(left.count())) <= 0) return false;
    char chunk[4096];
    const ssize_t n = read(stdout_fd_, chunk, sizeof chunk);
    if (n <= 0) return false;
    buffer_.append(chunk, static_cast<std::size_t>(n));
  }
}

int Child::Wait(std::chrono::milliseconds timeout) {
  if (pid_ <= 0) return -1;
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (!exited_) {
    const pid_t r = waitpid(pid_, &status_, WNOHANG);
    if (r == pid_) {
      exited_ = true;
      break;
    }
    if (std::chrono::steady_clock::now() > end) return -1;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return ExitCodeOf(status_);
}

void Child::Signal(int signal) {
  if (pid_ > 0 && !exited_) kill(pid_, signal);
}

std::string Child::ReadAllStderr() {
  if (stderr_fd_ < 0) return {};
  std::string text;
  char chunk[4096];
  ssize_t n;
  off_t offset = 0;
  while ((n = pread(stderr_fd_, chunk, sizeof chunk, offset)) > 0) {
    text.append(chunk, static_cast<std::size_t>(n));
    offset += n;
  }
  return text;
}

}  // namespace sextant::dds::testing
