// The minimal absolute pose solver of a generalized camera (a rig of cameras with known
// extrinsics, or any set of rays that need not meet): three rays and their world points give
// up to eight poses.
#pragma once

#include <Eigen/Core>
#include <array>

#include "sextant/core/rigid3.h"

namespace sextant {

// Ray i is origins[i] + l_i directions[i], l_i > 0, in the body (rig) frame: the centre of the
// camera that saw it and its bearing rotated into the body. The depths l_i satisfy three
// quadrics |(o_i + l_i d_i) - (o_j + l_j d_j)| = |X_i - X_j|; eliminating l_0 and then l_2 by
// resultants leaves an octic in l_1 (the Bezout bound; as in Nister and Stewenius 2007 and Lee
// et al. 2015), solved by its companion matrix. Each real root is back-substituted, the three
// depths polished together by Newton's method and kept when they satisfy all three constraints
// with l_i > 0; the pose then aligns the three points in both frames. Writes up to 8
// body_from_world poses (maps world points into the body frame, like cam_from_world) and
// returns their number. A central camera (all origins equal) gives SolveP3P's poses; two or
// three rays may come from one camera. Allocates nothing.
//
// Degenerate input gives 0, never a non-finite pose:
//  - coincident world points (a side shorter than 1e-10 of the triangle's size);
//  - collinear world points (the pose could turn freely about their line);
//  - three parallel rays (the depths only enter as differences: the body slides along them);
//  - non-finite or zero-length input.
// Rays in one plane (e.g. a horizontal rig seeing points at its own height) are not
// degenerate: solutions go to infinity and the octic's degree drops, which the solver allows.
int SolveGP3P(const std::array<Eigen::Vector3d, 3>& origins,
              const std::array<Eigen::Vector3d, 3>& directions,
              const std::array<Eigen::Vector3d, 3>& points, std::array<Rigid3, 8>* body_from_world);

}  // namespace sextant
