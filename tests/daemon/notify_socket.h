// Plays systemd's part for sd_notify: a datagram socket the child reports to (NOTIFY_SOCKET),
// with every message kept and timed.
#pragma once

#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace sextant::testing {

class NotifySocket {
 public:
  struct Message {
    std::chrono::steady_clock::time_point time;
    std::string text;
  };

  explicit NotifySocket(const std::filesystem::path& path) : path_(path) {
    fd_ = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un address{};
    address.sun_family = AF_UNIX;
    std::snprintf(address.sun_path, sizeof(address.sun_path), "%s", path.c_str());
    bound_ =
        fd_ >= 0 && bind(fd_, reinterpret_cast<const sockaddr*>(&address), sizeof(address)) == 0;
    timeval timeout{0, 50000};
    setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof(timeout));
    thread_ = std::thread([this] {
      char buffer[4096];
      while (!stop_.load()) {
        const ssize_t n = recv(fd_, buffer, sizeof(buffer), 0);
        if (n <= 0) continue;
        std::lock_guard lock(mutex_);
        messages_.push_back(
            {std::chrono::steady_clock::now(), std::string(buffer, static_cast<std::size_t>(n))});
      }
    });
  }
  ~NotifySocket() {
    stop_.store(true);
    thread_.join();
    if (fd_ >= 0) close(fd_);
    std::filesystem::remove(path_);
  }
  bool bound() const { return bound_; }
  std::vector<Message> messages() {
    std::lock_guard lock(mutex_);
    return messages_;
  }

 private:
  std::filesystem::path path_;
  int fd_ = -1;
  bool bound_ = false;
  std::atomic<bool> stop_{false};
  std::mutex mutex_;
  std::vector<Message> messages_;
  std::thread thread_;
};

}  // namespace sextant::testing
