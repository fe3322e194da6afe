// The minimal absolute pose solver: three 2D-3D correspondences give up to four poses.
#pragma once

#include <Eigen/Core>
#include <array>

#include "sextant/core/rigid3.h"

namespace sextant {

// Grunert's P3P in the formulation of Haralick et al. 1994 ("Review and analysis of solutions
// of the three point perspective pose estimation problem", IJCV 13(3)): the distances to the
// three points follow from a quartic; the pose from aligning the points in both frames.
// `bearings` are unit rays in the camera frame, `points` the world points. Writes up to 4
// cam_from_world poses and returns their number; degenerate input (collinear points,
// parallel rays) gives 0. Allocates nothing.
int SolveP3P(const std::array<Eigen::Vector3d, 3>& bearings,
             const std::array<Eigen::Vector3d, 3>& points, std::array<Rigid3, 4>* poses);

}  // namespace sextant
