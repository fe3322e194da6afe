// The part of Fig. 1 that works on one training image. Internal to the map builder; tests on
// hand-made scenes reach it through the module's src/ folder.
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

}  // namespace sextant
