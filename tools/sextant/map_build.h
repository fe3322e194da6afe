// One map build, as `sextant map build` runs it, for the commands that end in a map
// (`sextant map reconstruct --map`).
#pragma once

#include <filesystem>
#include <string>

#include "sextant/features/extractor.h"
#include "sextant/map_builder/builder.h"

namespace sextant::cli {

// The real-time extractor by default, so that a map built with defaults runs at frame rate in
// sextantd; at full resolution sextant-sift finds fewer keypoints than OpenCV's (which doubles
// the image first), and a contrast threshold of 0.02 restores them and opencv-sift's accuracy.
inline constexpr const char* kDefaultMapExtractor = "sextant-sift";
inline constexpr double kSextantSiftMapContrast = 0.02;

struct MapBuildJob {
  std::filesystem::path sfm, images, out;
  std::filesystem::path ply;     // optional dense cloud replacing the model's points
  std::filesystem::path report;  // optional report folder
  std::string normals = "pca";   // for points without: pca, view, none
  MapBuilderOptions builder;
  ExtractorOptions extractor;
};

// Reads the model, builds and writes the map (atomically), and logs its figures and warnings.
// Throws InputError / IoError.
void BuildMapFile(const MapBuildJob& job);
// `sextant map build`'s defaults.
MapBuildJob DefaultMapBuildJob(const std::filesystem::path& sfm,
                               const std::filesystem::path& images,
                               const std::filesystem::path& out, bool show_progress);

}  // namespace sextant::cli
