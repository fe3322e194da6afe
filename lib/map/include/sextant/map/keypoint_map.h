// The sparse 3D keypoint map that the tracker keeps in memory (Lin et al. 2013, sec. 2.1-2.2).
//
// Struct of arrays, indexed by keypoint; variable-length data (descriptors, observations) in
// CSR form: keypoint i owns rows [offsets[i], offsets[i+1]).
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "sextant/core/camera.h"
#include "sextant/core/rigid3.h"
#include "sextant/features/features.h"
#include "sextant/map/descriptor_forest.h"

namespace sextant {

// A training image as the builder saw it: the tracker uses its camera when none is given.
struct TrainingImage {
  std::string name;
  Camera camera;
  Rigid3 cam_from_world;
};

// One training view in which a keypoint appeared as a 2D keypoint (is2DKeypoint in Fig. 1).
struct KeypointObservation {
  std::uint32_t image_index = 0;  // into KeypointMap::images
  float x = 0, y = 0;             // the 2D keypoint, pixels
  float scale = 0;                // its SIFT scale (diameter, pixels)
  float orientation = 0;          // degrees
};
static_assert(sizeof(KeypointObservation) == 20);

enum class DescriptorAggregation {
  kMean,              // eq. (2): the mean of the 2D descriptors
  kRenormalizedMean,  // the mean rescaled to the L2 norm of a SIFT descriptor
  kMedoid,            // the 2D descriptor closest (L2) to all others
  kAll,               // every view's descriptor
};
std::string_view DescriptorAggregationName(DescriptorAggregation a);

struct KeypointMap {
  ExtractorInfo extractor;
  std::string settings_json;    // the builder's options and inputs, as JSON, for `map info`
  std::uint64_t points_in = 0;  // 3D points considered by the builder
  std::vector<TrainingImage> images;

  std::vector<Eigen::Vector3d> positions;          // world frame
  std::vector<Eigen::Vector3f> normals;            // unit; zero when the input had none
  std::vector<std::uint16_t> num_visible;          // n_i1: training images the point projects into
  std::vector<std::uint16_t> num_detected;         // n_i2: images where it appears as a 2D keypoint
  std::vector<std::uint32_t> descriptor_offsets;   // size() + 1 entries
  std::vector<std::uint8_t> descriptors;           // kDescriptorSize bytes per row
  std::vector<std::uint32_t> observation_offsets;  // size() + 1 entries
  std::vector<KeypointObservation> observations;

  // How far the keypoints reproject from their own observations in the training images (RMS,
  // pixels): the error level of the map and its training camera, which the tracker's verdict
  // follows. Set by the builder and recorded in the file; negative when not measured (the reader
  // then computes it with ObservationRmsError).
  double observation_rms_px = -1;

  // KD-trees over the descriptor rows, for global matching; empty when the map has none (the
  // matcher then builds them).
  DescriptorForest forest;

  std::size_t size() const { return positions.size(); }
  std::size_t num_descriptors() const { return descriptors.size() / kDescriptorSize; }
  // Empty when the arrays agree with each other, otherwise the first inconsistency.
  std::string Validate() const;
};

// The RMS distance between each keypoint's projection into a training image and its observation
// there, over every observation (0 for a map without any). The map must be valid.
double ObservationRmsError(const KeypointMap& map);

}  // namespace sextant
