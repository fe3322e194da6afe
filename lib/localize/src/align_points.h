// Shared by the minimal solvers (P3P, gP3P): the rigid transform between two point triples.
#pragma once

#include <Eigen/Core>
#include <array>

#include "sextant/core/rigid3.h"

namespace sextant {

// The rigid transform taking `from` to `to` (three pairs, same distances), Kabsch's method.
// Allocates nothing.
Rigid3 AlignPoints(const std::array<Eigen::Vector3d, 3>& from,
                   const std::array<Eigen::Vector3d, 3>& to);

}  // namespace sextant
