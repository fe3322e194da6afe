#include "sextant/core/file_bytes.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

#include "sextant/core/error.h"
#include "sextant/core/huge_pages.h"

namespace sextant {
namespace {

class Descriptor {
 public:
  explicit Descriptor(int fd) : fd_(fd) {}
  ~Descriptor() {
    if (fd_ >= 0) ::close(fd_);
  }
  Descriptor(const Descriptor&) = delete;
  Descriptor& operator=(const Descriptor&) = delete;
  int get() const { return fd_; }

 private:
  int fd_;
};

}  // namespace

FileBytes FileBytes::Read(const std::filesystem::path& path) {
  const Descriptor fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
  if (fd.get() < 0) ThrowInputError(path, std::string("cannot open: ") + std::strerror(errno));
  struct stat info {};
  if (::fstat(fd.get(), &info) != 0) {
    ThrowInputError(path, std::string("cannot read: ") + std::strerror(errno));
  }
  if (!S_ISREG(info.st_mode)) ThrowInputError(path, "not a regular file");
  FileBytes bytes;
  bytes.size_ = static_cast<std::size_t>(info.st_size);
  bytes.data_.reset(new char[bytes.size_ == 0 ? 1 : bytes.size_]);  // no value-initialisation
  AdviseHugePages(bytes.data_.get(), bytes.size_);
  std::size_t done = 0;
  while (done < bytes.size_) {
    const ssize_t n = ::read(fd.get(), bytes.data_.get() + done, bytes.size_ - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) ThrowInputError(path, std::string("cannot read: ") + std::strerror(errno));
    if (n == 0) ThrowInputError(path, "the file shrank while it was read");
    done += static_cast<std::size_t>(n);
  }
  return bytes;
}

}  // namespace sextant
