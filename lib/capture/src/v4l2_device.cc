#include "sextant/capture/v4l2_device.h"

#include <fcntl.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>

namespace sextant {
namespace {

class SystemV4l2Device final : public V4l2Device {
 public:
  ~SystemV4l2Device() override { Close(); }

  int Open(const std::string& path) override {
    Close();
    fd_ = ::open(path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
    return fd_ < 0 ? errno : 0;
  }
  void Close() override {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  int Ioctl(unsigned long request, void* arg) override {
    if (fd_ < 0) return EBADF;
    int result = 0;
    do {
      result = ::ioctl(fd_, request, arg);
    } while (result == -1 && errno == EINTR);
    return result == -1 ? errno : 0;
  }
  int Mmap(std::size_t length, std::int64_t offset, void** address) override {
    if (fd_ < 0) return EBADF;
    void* mapped = ::mmap(nullptr, length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_,
                          static_cast<off_t>(offset));
    if (mapped == MAP_FAILED) return errno;
    *address = mapped;
    return 0;
  }
  int Munmap(void* address, std::size_t length) override {
    return ::munmap(address, length) == 0 ? 0 : errno;
  }
  int Poll(int timeout_ms, bool* readable) override {
    if (fd_ < 0) return EBADF;
    pollfd entry{fd_, POLLIN, 0};
    const int result = ::poll(&entry, 1, timeout_ms);
    if (result < 0) {
      *readable = false;
      return errno == EINTR ? 0 : errno;
    }
    if (entry.revents & POLLNVAL) return EBADF;
    // POLLERR/POLLHUP: let DQBUF tell what happened (ENODEV after an unplug).
    *readable = result > 0 && (entry.revents & (POLLIN | POLLERR | POLLHUP)) != 0;
    return 0;
  }

 private:
  int fd_ = -1;
};

}  // namespace

std::unique_ptr<V4l2Device> CreateSystemV4l2Device() {
  return std::make_unique<SystemV4l2Device>();
}

}  // namespace sextant
