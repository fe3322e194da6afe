// The part of Fig. 1 that works on one training image, and the correspondences it yields. Internal
// to the map builder; tests on hand-made scenes reach it through the module's src/ folder.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "sextant/map_builder/builder.h"

namespace sextant {

// For each point, whether it is visible (n_i1 counts) and, when exactly one detection lies
// within th_d, the index of that keypoint (-1 otherwise).
struct ViewMatch {
  std::vector<std::uint8_t> visible;
  std::vector<std::int32_t> keypoint;
  // Bit r set when exactly one detection lies within report_radii[r] (collect_report only).
  std::vector<std::uint8_t> unique_within_radius;
};
ViewMatch MatchPointsToView(const std::vector<Eigen::Vector3d>& points,
                            const std::vector<Eigen::Vector3d>& normals, const Camera& camera,
                            const Rigid3& cam_from_world, const std::vector<Keypoint>& keypoints,
                            const MapBuilderOptions& options);

// One view's correspondence: the 2D keypoint (first of its position) and all keypoints at that
// position (the orientation duplicates), whose descriptors are candidates.
struct Correspondence {
  std::uint32_t point = 0;
  std::uint32_t image = 0;
  KeypointObservation observation;
  std::vector<std::uint8_t> candidates;            // rows of 128 bytes
  std::vector<KeypointObservation> candidate_obs;  // one per row
};

// The correspondences of one view (image index `image`) from its match: one per point that
// found a keypoint, with the descriptors of every keypoint at that position as candidates.
std::vector<Correspondence> ViewCorrespondences(const Features& features, const ViewMatch& match,
                                                std::uint32_t image,
                                                const MapBuilderOptions& options);

}  // namespace sextant
