// Which files are images: one list for folders of frames, of training views and of queries.
#pragma once

#include <filesystem>
#include <string>

namespace sextant {

// True for the extensions the readers decode (any case): png jpg jpeg pgm ppm bmp tif tiff webp.
bool IsImageFile(const std::filesystem::path& path);
// The same list, space-separated, for messages ("png jpg jpeg ...").
std::string ImageExtensionList();

}  // namespace sextant
