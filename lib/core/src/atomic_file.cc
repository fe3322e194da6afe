#include "sextant/core/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <random>
#include <sstream>
#include <string>
#include <utility>

#include "sextant/core/error.h"

namespace sextant {
namespace {

// Removes the temporary file unless released: every early exit, thrown or not, cleans up.
class TemporaryFile {
 public:
  explicit TemporaryFile(std::filesystem::path path) : path_(std::move(path)) {}
  ~TemporaryFile() {
    if (!path_.empty()) std::remove(path_.c_str());
  }
  TemporaryFile(const TemporaryFile&) = delete;
  TemporaryFile& operator=(const TemporaryFile&) = delete;
  void Release() { path_.clear(); }

 private:
  std::filesystem::path path_;
};

void WriteAll(int fd, const std::string& bytes, const std::filesystem::path& path) {
  const char* data = bytes.data();
  std::size_t left = bytes.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, data, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      ThrowIoError("cannot write", path);
    }
    data += n;
    left -= static_cast<std::size_t>(n);
  }
}

}  // namespace

void WriteFileAtomically(const std::filesystem::path& path,
                         const std::function<void(std::ostream&)>& write) {
  // Serialise to memory first: outputs are small next to RAM, and it keeps stream state simple.
  std::ostringstream buffer(std::ios::binary);
  write(buffer);
  if (!buffer) throw IoError("cannot serialise " + path.string());
  const std::string bytes = std::move(buffer).str();

  std::random_device entropy;
  const std::filesystem::path temporary = path.string() + ".tmp" + std::to_string(::getpid()) +
                                          "-" + std::to_string(entropy() % 100000);
  const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) ThrowIoError("cannot create", temporary);
  TemporaryFile guard(temporary);
  try {
    // Errors name the file the user asked for; its temporary is removed by the guard.
    WriteAll(fd, bytes, path);
    if (::fsync(fd) != 0) ThrowIoError("cannot flush", path);
  } catch (...) {
    ::close(fd);
    throw;
  }
  if (::close(fd) != 0) ThrowIoError("cannot close", path);
  if (std::rename(temporary.c_str(), path.c_str()) != 0) ThrowIoError("cannot rename to", path);
  guard.Release();
}

}  // namespace sextant
