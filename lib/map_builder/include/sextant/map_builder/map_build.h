// One map build as `sextant map build` runs it, with the defaults of every map built: the one
// home of those defaults (the command line, `sextant map reconstruct --map` and the scripts
// that call them all get them from here).
#pragma once

#include <filesystem>
#include <string>

#include "sextant/features/extractor.h"
#include "sextant/map_builder/builder.h"

namespace sextant {

// The real-time extractor by default, so that a map built with defaults runs at frame rate in
// sextantd; at full resolution sextant-sift finds fewer keypoints than OpenCV's (which doubles
// the image first), and a contrast threshold of 0.02 restores them and opencv-sift's accuracy on
// every shared scene (docs/map-builder.md).
inline constexpr const char* kDefaultMapExtractor = kSextantSiftName;
inline constexpr double kDefaultMapSextantSiftContrast = 0.02;
// ... on the doubled image, as OpenCV and COLMAP extract: the map then holds the fine keypoints
// too, which `sextant locate` finds in stills at the same octave (more accurate on stills, and
// two to three times the keypoints where training views are few), while sextantd still extracts
// its frames at 0 (TrackerExtractorOptions) and compares only the map rows of its size
// (docs/map-builder.md, "Measured").
inline constexpr int kDefaultMapFirstOctave = -1;
// ... except for training images whose longer side is above this: doubling a 3072x2048 image
// found the same keypoints and the same accuracy at 3x the time and 3.5x the memory (2.5 GB
// with two threads), so such images start at full resolution.
inline constexpr int kDefaultMapMaxDoubledSide = 2000;
// The first octave of a map built with defaults from training images whose longer side is
// `longest_side` pixels.
int DefaultMapFirstOctave(int longest_side);

// The contrast threshold a map build uses with `implementation` when none is given: the one
// above for the default extractor, the extractor's own default otherwise.
double DefaultMapContrastThreshold(const std::string& implementation);
// The extractor of a map built with defaults.
ExtractorOptions DefaultMapExtractorOptions();

struct MapBuildJob {
  std::filesystem::path sfm;     // a COLMAP model folder, or a Bundler bundle.out
  std::filesystem::path images;  // the training images
  std::filesystem::path out;     // the map file, written atomically
  std::filesystem::path ply;     // optional dense cloud replacing the model's points
  std::filesystem::path report;  // optional report folder
  std::string normals = "pca";   // for points without: pca, view, none
  MapBuilderOptions builder;
  ExtractorOptions extractor = DefaultMapExtractorOptions();
  // The extractor's first octave follows the training images' size (DefaultMapFirstOctave);
  // false when the user chose it.
  bool first_octave_from_images = true;

  void Check() const;  // throws InputError naming the bad field
};

// Reads the model (Bundler when `sfm` ends in .out, with list.txt beside it; else COLMAP),
// builds and writes the map, and logs its figures and warnings. Throws InputError / IoError.
void BuildMapFile(const MapBuildJob& job);

}  // namespace sextant
