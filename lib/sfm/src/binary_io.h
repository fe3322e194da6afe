// Private helpers of the binary readers and writers: little-endian values with byte offsets in
// every error ("name: byte offset N: what"), and counts checked against the bytes that remain.
#pragma once

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <istream>
#include <memory>
#include <ostream>
#include <sstream>
#include <string>
#include <string_view>
#include <type_traits>

#include "sextant/core/error.h"

namespace sextant::internal {

template <typename T>
T FromLittleEndian(const char* bytes) {
  std::array<char, sizeof(T)> buffer;
  std::memcpy(buffer.data(), bytes, sizeof(T));
  if constexpr (std::endian::native == std::endian::big) std::reverse(buffer.begin(), buffer.end());
  T value;
  std::memcpy(&value, buffer.data(), sizeof(T));
  return value;
}

template <typename T>
void WriteLittleEndian(std::ostream& out, T value) {
  static_assert(std::is_arithmetic_v<T>);
  std::array<char, sizeof(T)> buffer;
  std::memcpy(buffer.data(), &value, sizeof(T));
  if constexpr (std::endian::native == std::endian::big) std::reverse(buffer.begin(), buffer.end());
  out.write(buffer.data(), sizeof(T));
}

class BinaryReader {
 public:
  BinaryReader(std::istream& in, std::string name) : in_(&in), name_(std::move(name)) {
    // The size bounds every count read later; a stream that cannot seek is copied to memory.
    const std::istream::pos_type start = in.tellg();
    if (start != std::istream::pos_type(-1) && in.seekg(0, std::ios::end)) {
      const std::istream::pos_type end = in.tellg();
      in.seekg(start);
      if (end != std::istream::pos_type(-1) && in) {
        // Offsets count from the start of the stream, so that they match the file's.
        offset_ = static_cast<std::uint64_t>(static_cast<std::streamoff>(start));
        size_ = static_cast<std::uint64_t>(static_cast<std::streamoff>(end));
        return;
      }
    }
    in.clear();
    std::ostringstream copy;
    copy << in.rdbuf();
    owned_ = std::make_unique<std::istringstream>(std::move(copy).str());
    in_ = owned_.get();
    size_ = owned_->str().size();
  }

  std::uint64_t offset() const { return offset_; }
  std::uint64_t remaining() const { return size_ > offset_ ? size_ - offset_ : 0; }
  const std::string& name() const { return name_; }

  [[noreturn]] void Fail(std::uint64_t at, const std::string& what) const {
    ThrowInputError(name_, "byte offset " + std::to_string(at) + ": " + what);
  }

  void ReadBytes(char* out, std::uint64_t n, std::string_view what) {
    if (n > remaining()) {
      Fail(offset_, "file ends: expected " + std::string(what) + " (" + std::to_string(n) +
                        " bytes), only " + std::to_string(remaining()) + " left");
    }
    in_->read(out, static_cast<std::streamsize>(n));
    if (static_cast<std::uint64_t>(in_->gcount()) != n) {
      Fail(offset_, "cannot read " + std::string(what));
    }
    offset_ += n;
  }

  template <typename T>
  T Read(std::string_view what) {
    std::array<char, sizeof(T)> bytes;
    ReadBytes(bytes.data(), sizeof(T), what);
    return FromLittleEndian<T>(bytes.data());
  }
  double ReadFinite(std::string_view what) {
    const std::uint64_t at = offset_;
    const double value = Read<double>(what);
    if (!std::isfinite(value)) Fail(at, std::string(what) + " is not finite");
    return value;
  }

  // A count of items of at least `min_item_bytes` each: refused when the items could not fit in
  // what is left of the file, so no allocation is ever sized by a corrupt count.
  std::uint64_t ReadCount(std::string_view what, std::uint64_t min_item_bytes) {
    const std::uint64_t at = offset_;
    const std::uint64_t count = Read<std::uint64_t>(what);
    if (min_item_bytes > 0 && count > remaining() / min_item_bytes) {
      Fail(at, std::string(what) + " is " + std::to_string(count) + ", but " +
                   std::to_string(count) + " items of at least " + std::to_string(min_item_bytes) +
                   " bytes cannot fit in the " + std::to_string(remaining()) +
                   " bytes left (truncated or corrupt file?)");
    }
    return count;
  }

  // A NUL-terminated string, at most what is left of the file.
  std::string ReadCString(std::string_view what) {
    const std::uint64_t at = offset_;
    std::string out;
    for (;;) {
      if (remaining() == 0) Fail(at, "file ends inside " + std::string(what) + " (no NUL)");
      const char c = Read<char>(what);
      if (c == '\0') return out;
      out.push_back(c);
    }
  }

  void ExpectEnd(std::string_view after) const {
    if (remaining() != 0) {
      Fail(offset_, std::to_string(remaining()) + " unexpected bytes after " + std::string(after));
    }
  }

 private:
  std::istream* in_;
  std::unique_ptr<std::istringstream> owned_;
  std::string name_;
  std::uint64_t size_ = 0;    // offset of the end of the stream
  std::uint64_t offset_ = 0;  // of the next byte
};

}  // namespace sextant::internal
