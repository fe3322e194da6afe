// The system calls V4L2 capture needs, behind an interface so the capture code runs against a
// fake camera (sextant::fake_camera) on machines without one.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

namespace sextant {

// Errors are returned as errno values (0 = success). One device per open file; not thread-safe.
class V4l2Device {
 public:
  virtual ~V4l2Device() = default;
  virtual int Open(const std::string& path) = 0;
  virtual void Close() = 0;
  virtual int Ioctl(unsigned long request, void* arg) = 0;
  virtual int Mmap(std::size_t length, std::int64_t offset, void** address) = 0;
  virtual int Munmap(void* address, std::size_t length) = 0;
  // Waits up to timeout_ms for a filled buffer. *readable is also set on POLLERR/POLLHUP so that
  // the next DQBUF reports the real error (ENODEV after an unplug).
  virtual int Poll(int timeout_ms, bool* readable) = 0;
};

// open(O_RDWR | O_NONBLOCK | O_CLOEXEC), ioctl retried on EINTR, mmap(MAP_SHARED), poll.
std::unique_ptr<V4l2Device> CreateSystemV4l2Device();

}  // namespace sextant
