#include "sextant/map/keypoint_map.h"

#include <fmt/format.h>

#include <cmath>

namespace sextant {

std::string_view DescriptorAggregationName(DescriptorAggregation a) {
  switch (a) {
    case DescriptorAggregation::kMean:
      return "mean";
    case DescriptorAggregation::kRenormalizedMean:
      return "renormalized-mean";
    case DescriptorAggregation::kMedoid:
      return "medoid";
    case DescriptorAggregation::kAll:
      return "all";
  }
  return "?";
}

namespace {

std::string ValidateOffsets(const std::vector<std::uint32_t>& offsets, std::size_t n,
                            std::size_t rows, std::string_view what) {
  if (offsets.size() != n + 1) {
    return fmt::format("{} offsets: {} entries for {} keypoints", what, offsets.size(), n);
  }
  if (offsets.front() != 0 || offsets.back() != rows) {
    return fmt::format("{} offsets do not span the {} rows", what, rows);
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (offsets[i] > offsets[i + 1]) return fmt::format("{} offsets decrease at {}", what, i);
  }
  return {};
}

}  // namespace

std::string KeypointMap::Validate() const {
  const std::size_t n = positions.size();
  if (normals.size() != n || num_visible.size() != n || num_detected.size() != n) {
    return "per-keypoint arrays differ in length";
  }
  if (descriptors.size() % kDescriptorSize != 0) return "descriptor bytes not a multiple of 128";
  if (std::string e = ValidateOffsets(descriptor_offsets, n, num_descriptors(), "descriptor");
      !e.empty()) {
    return e;
  }
  if (std::string e = ValidateOffsets(observation_offsets, n, observations.size(), "observation");
      !e.empty()) {
    return e;
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (descriptor_offsets[i] == descriptor_offsets[i + 1]) {
      return fmt::format("keypoint {} has no descriptor", i);
    }
    if (num_detected[i] > num_visible[i]) {
      return fmt::format("keypoint {}: n_i2 {} exceeds n_i1 {}", i, num_detected[i],
                         num_visible[i]);
    }
    if (!positions[i].allFinite() || !normals[i].allFinite()) {
      return fmt::format("keypoint {} has a non-finite position or normal", i);
    }
  }
  for (const KeypointObservation& o : observations) {
    if (o.image_index >= images.size()) return "observation names a missing training image";
  }
  if (std::string e = forest.Validate(num_descriptors()); !e.empty()) return e;
  return {};
}

double ObservationRmsError(const KeypointMap& map) {
  double sum = 0;
  std::size_t count = 0;
  for (std::size_t i = 0; i < map.size(); ++i) {
    for (std::uint32_t o = map.observation_offsets[i]; o < map.observation_offsets[i + 1]; ++o) {
      const KeypointObservation& obs = map.observations[o];
      if (obs.image_index >= map.images.size()) continue;
      const TrainingImage& image = map.images[obs.image_index];
      const Eigen::Vector3d x = image.cam_from_world * map.positions[i];
      if (!(x.z() > 0)) continue;
      sum += (image.camera.ImageFromCam(x) - Eigen::Vector2d(obs.x, obs.y)).squaredNorm();
      ++count;
    }
  }
  return count > 0 ? std::sqrt(sum / static_cast<double>(count)) : 0.0;
}

}  // namespace sextant
