// Bundler v0.3 reconstructions: bundle.out with its list.txt (the paper's SfM tool).
//
// Bundler cameras look down -z with y up, and its image coordinates have their origin at the
// image centre with y up; the reader converts to Sextant's camera (z forward, y down) and pixel
// convention. bundle.out does not record image sizes, so they are read from the image files.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <istream>
#include <optional>
#include <string>
#include <utility>

#include "sextant/sfm/reconstruction.h"

namespace sextant {

// `list_txt` names one image per camera (first token of each line), relative to `image_dir`.
// Cameras with f = 0 (unregistered in Bundler) are left out, as are their observations.
Reconstruction ReadBundler(const std::filesystem::path& bundle_out,
                           const std::filesystem::path& list_txt,
                           const std::filesystem::path& image_dir);

// The same from streams (the fuzz target reads from memory): `image_size` gives an image's
// width and height from the camera's index and its list.txt name, or nothing when it cannot (an
// InputError follows).
using ImageSizeLookup =
    std::function<std::optional<std::pair<int, int>>(std::uint64_t camera, const std::string&)>;
Reconstruction ReadBundler(std::istream& bundle_out, const std::string& bundle_name,
                           std::istream& list_txt, const std::string& list_name,
                           const ImageSizeLookup& image_size);

}  // namespace sextant
