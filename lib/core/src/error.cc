#include "sextant/core/error.h"

#include <fmt/format.h>

#include <cerrno>
#include <cstring>

namespace sextant {

void ThrowInputError(const std::filesystem::path& path, const std::string& what) {
  throw InputError(fmt::format("{}: {}", path.string(), what));
}

void ThrowInputError(const std::filesystem::path& path, std::size_t line, const std::string& what) {
  throw InputError(fmt::format("{}:{}: {}", path.string(), line, what));
}

void ThrowIoError(const std::string& what, const std::filesystem::path& path) {
  const int saved_errno = errno;
  throw IoError(fmt::format("{}: {}: {}", what, path.string(), std::strerror(saved_errno)));
}

}  // namespace sextant
