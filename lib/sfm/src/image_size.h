// The pixel size of an image file, for formats (Bundler) that do not record it.
#pragma once

#include <filesystem>
#include <optional>
#include <utility>

namespace sextant::internal {

// (width, height) as stored in the file (EXIF orientation is ignored, as Bundler ignores it);
// nullopt when the file cannot be read as an image. PNG and JPEG sizes come from the header
// alone; other formats are decoded by OpenCV.
std::optional<std::pair<int, int>> ReadImageSize(const std::filesystem::path& path);

}  // namespace sextant::internal
