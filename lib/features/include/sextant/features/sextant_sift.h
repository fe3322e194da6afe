// Sextant's own SIFT: Lowe's detector and descriptor with OpenCV's conventions (keypoint size
// and angle, descriptor bin order and byte scale), vectorised with Highway and allocation-free
// per frame once sized. docs/features.md gives the choices and the measurements.
#pragma once

#include <cstddef>
#include <memory>
#include <opencv2/core/mat.hpp>

#include "sextant/features/extractor.h"

namespace sextant {

// Bumped whenever the descriptors or keypoints of the same image and settings change.
inline constexpr const char* kSextantSiftVersion = "1";

// The instruction set the vectorised loops run with on this CPU (Highway's name, e.g. "AVX3").
const char* SextantSiftInstructionSet();

// Where the time of the last Extract went, milliseconds.
struct SiftStageTimes {
  double pyramid_ms = 0;      // base image, Gaussian blurs, DoG
  double detection_ms = 0;    // extremum scan, sub-pixel refinement
  double orientation_ms = 0;  // gradient planes, orientation histograms
  double descriptor_ms = 0;   // selection, descriptors, output
};

class SextantSiftExtractor final : public FeatureExtractor {
 public:
  // Throws InputError naming the bad option.
  explicit SextantSiftExtractor(const ExtractorOptions& options);
  ~SextantSiftExtractor() override;
  SextantSiftExtractor(const SextantSiftExtractor&) = delete;
  SextantSiftExtractor& operator=(const SextantSiftExtractor&) = delete;

  ExtractorInfo Info() const override;
  // `gray` must be CV_8UC1 (any row step); InputError otherwise. An image too small for one
  // octave (either side under 16 pixels), or empty, gives no features. Buffers are sized on the
  // first image of a size and reused: later images of that size allocate nothing beyond growth
  // of `features` and of the keypoint list.
  void Extract(const cv::Mat& gray, Features* features) override;

  const SiftStageTimes& last_stage_times() const;
  // Bytes of the buffers sized for the last image (0 before the first).
  std::size_t buffer_bytes() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace sextant
