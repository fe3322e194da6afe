// libFuzzer target: Bundler v0.3 bundle.out with its list.txt. The input is split at the first
// NUL byte: list.txt before it, bundle.out after it. Every image is taken as 640x480, since the
// real reader looks the sizes up in image files.
#include <cstdint>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>

#include "sextant/core/error.h"
#include "sextant/sfm/bundler.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  const std::size_t split = input.find('\0');
  std::istringstream list(std::string(input.substr(0, split)));
  std::istringstream bundle(split == std::string_view::npos ? std::string()
                                                            : std::string(input.substr(split + 1)));
  try {
    sextant::ReadBundler(bundle, "bundle.out", list, "list.txt",
                         [](std::uint64_t, const std::string&) {
                           return std::optional<std::pair<int, int>>(std::pair(640, 480));
                         });
  } catch (const sextant::InputError&) {
  }
  return 0;
}
