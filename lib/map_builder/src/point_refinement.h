// A 3D keypoint moved onto the extractor's own detections of it: the model's point was
// triangulated from another detector's keypoints, up to th_d pixels away from the ones that
// carry the map's descriptors, and a query matched to those descriptors is seen where they are.
#pragma once

#include <Eigen/Core>
#include <span>

#include "sextant/map/keypoint_map.h"

namespace sextant {

struct PointRefinementOptions {
  // Below this widest angle between two viewing rays the depth is too poorly constrained to move
  // the point along it (COLMAP's triangulator uses 1.5 degrees).
  double min_triangulation_angle_deg = 1.5;
  // Every observation must reproject within this after refinement (the association radius th_d):
  // a point that fits its detections only by leaving one of them far off keeps its position.
  double max_error_px = 1.5;
};

// Gauss-Newton on the reprojection error of `observations` from `position`. Returns the refined
// position, or `position` itself when the views are too few or too narrow, a view would fall
// behind its camera, an error would exceed max_error_px, or the fit would not improve.
Eigen::Vector3d RefineToObservations(const Eigen::Vector3d& position,
                                     std::span<const KeypointObservation> observations,
                                     std::span<const TrainingImage> images,
                                     const PointRefinementOptions& options);

}  // namespace sextant
