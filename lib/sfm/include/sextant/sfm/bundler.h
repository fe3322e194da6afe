// Bundler v0.3 reconstructions: bundle.out with its list.txt (the paper's SfM tool).
//
// Bundler cameras look down -z with y up, and its image coordinates have their origin at the
// image centre with y up; the reader converts to Sextant's camera (z forward, y down) and pixel
// convention. bundle.out does not record image sizes, so they are read from the image files.
#pragma once

#include <filesystem>

#include "sextant/sfm/reconstruction.h"

namespace sextant {

// `list_txt` names one image per camera (first token of each line), relative to `image_dir`.
// Cameras with f = 0 (unregistered in Bundler) are left out, as are their observations.
Reconstruction ReadBundler(const std::filesystem::path& bundle_out,
                           const std::filesystem::path& list_txt,
                           const std::filesystem::path& image_dir);

}  // namespace sextant
