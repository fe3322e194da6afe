// The SIFT extractor shared by the map builder and the tracker.
#pragma once

#include <filesystem>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <string>

#include "sextant/features/features.h"
#include "sextant/features/sift_options.h"

namespace sextant {

enum class DescriptorNormalization {
  kSift,      // Lowe's: L2-normalised, clipped at 0.2, renormalised, scaled to bytes
  kRootSift,  // Arandjelovic & Zisserman 2012: L1-normalise, square root (Hellinger kernel)
};

// The extractors by name (ExtractorOptions::implementation, ExtractorInfo::name): the one place
// that spells them.
inline constexpr const char* kOpenCvSiftName = "opencv-sift";
inline constexpr const char* kSextantSiftName = "sextant-sift";  // docs/features.md

struct ExtractorOptions {
  std::string implementation = kOpenCvSiftName;  // or kSextantSiftName
  int max_features = 0;                          // keep the strongest N, 0 = all
  int num_octave_layers = 3;                     // scales per octave (Lowe's s)
  double contrast_threshold = 0.04;  // DoG contrast, OpenCV's units (divided by s internally)
  double edge_threshold = 10;        // ratio of principal curvatures
  double sigma = 1.6;                // blur of the first octave's base image
  DescriptorNormalization normalization = DescriptorNormalization::kSift;
  SextantSiftOptions sextant_sift;  // read by sextant-sift only

  void Check() const;  // throws InputError naming the bad field
};

class FeatureExtractor {
 public:
  virtual ~FeatureExtractor() = default;
  virtual ExtractorInfo Info() const = 0;
  // Detects keypoints and computes descriptors on an 8-bit single-channel image.
  virtual void Extract(const cv::Mat& gray, Features* features) = 0;
};

std::unique_ptr<FeatureExtractor> CreateFeatureExtractor(const ExtractorOptions& options);

// The options that reproduce the extractor a map records (its name and "key=value;..."
// settings), so that the tracker extracts what the map was built with. Throws InputError naming
// the setting when the identity cannot be reproduced (an unknown extractor or key).
ExtractorOptions ExtractorOptionsFromInfo(const ExtractorInfo& info);

// Whether descriptors of `query` compare with those of a map built by `map`: the same
// extractor, version and settings, except that sextant-sift's first octave may differ. The
// octaves both pyramids have describe a keypoint alike; a map built on the doubled image (-1)
// also holds the finer keypoints, which only a query that doubles its image finds
// (docs/features.md, "A map for both").
bool DescriptorsComparable(const ExtractorInfo& map, const ExtractorInfo& query);

// What a real-time tracker extracts against a map built by `map`: the same extractor, but never
// on the doubled image (a first octave of at least 0), which costs four times as much per frame.
ExtractorOptions TrackerExtractorOptions(const ExtractorInfo& map);

// RootSIFT from a SIFT descriptor, both as bytes (scaled so that the L2 norm is about 512, like
// OpenCV's SIFT bytes).
void RootSiftFromSift(const std::uint8_t* sift, std::uint8_t* root_sift);

}  // namespace sextant
