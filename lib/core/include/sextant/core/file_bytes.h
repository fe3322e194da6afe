// A whole file in memory, read with one copy and no zero-fill first: map files reach hundreds
// of MiB, and a std::string would be filled with zeros before the read overwrites them.
#pragma once

#include <cstddef>
#include <filesystem>
#include <memory>
#include <string_view>

namespace sextant {

class FileBytes {
 public:
  // Throws InputError naming the file when it cannot be opened or read to the end.
  static FileBytes Read(const std::filesystem::path& path);

  std::string_view view() const { return {data_.get(), size_}; }
  std::size_t size() const { return size_; }

 private:
  std::unique_ptr<char[]> data_;
  std::size_t size_ = 0;
};

}  // namespace sextant
