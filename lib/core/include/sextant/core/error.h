// Errors at the edges of Sextant (readers, writers, options). The per-frame path never throws;
// it returns status values instead.
#pragma once

#include <cstddef>
#include <filesystem>
#include <stdexcept>
#include <string>

namespace sextant {

// Bad input from a user or another tool: a malformed file, a missing image, an invalid option.
// The message names what and where ("path:line: what was expected").
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// An I/O failure of the machine rather than of the input (disk full, permission denied).
class IoError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Throws InputError with "path: what".
[[noreturn]] void ThrowInputError(const std::filesystem::path& path, const std::string& what);
// Throws InputError with "path:line: what" (line counts from 1).
[[noreturn]] void ThrowInputError(const std::filesystem::path& path, std::size_t line,
                                  const std::string& what);
// Throws IoError with "what: path: strerror(errno)".
[[noreturn]] void ThrowIoError(const std::string& what, const std::filesystem::path& path);

}  // namespace sextant
