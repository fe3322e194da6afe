#include "sextant/image/image_files.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <string_view>

namespace sextant {
namespace {

constexpr std::array<std::string_view, 9> kExtensions = {"png", "jpg", "jpeg", "pgm", "ppm",
                                                         "bmp", "tif", "tiff", "webp"};

}  // namespace

bool IsImageFile(const std::filesystem::path& path) {
  std::string extension = path.extension().string();
  if (extension.size() < 2) return false;
  extension.erase(0, 1);
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return std::find(kExtensions.begin(), kExtensions.end(), extension) != kExtensions.end();
}

std::string ImageExtensionList() {
  std::string list;
  for (const std::string_view extension : kExtensions) {
    if (!list.empty()) list += ' ';
    list += extension;
  }
  return list;
}

}  // namespace sextant
