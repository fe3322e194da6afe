// How large a trajectory's turns are against the true ones, about the camera's own axes.
//
// A focal length that is off by a few per cent scales the pan and tilt a reconstruction sees
// (rotation about the camera's x and y axes: the image moves f * angle) but not the roll about
// its optical axis. No similarity transform can undo that, so it shows as a "bend" after any
// alignment; this tells it from other errors.
#pragma once

#include <cstddef>
#include <vector>

#include "sextant/core/rigid3.h"

namespace sextant {

struct RotationScale {
  double pan_tilt = 1;  // least-squares slope of the estimated turns on the true ones, x and y
  double roll = 1;      // the same about z
  std::size_t pairs = 0;
  bool Measured() const { return pairs > 0; }
};

// `estimated` and `truth` are the same frames' cam_from_world, in time order. Each frame is
// paired with its next `neighbours`: short steps, so that the rotation vectors of the steps
// compare component by component. Pairs whose true turn is under 0.05 degrees say nothing and
// are left out; with none left, pairs is 0 and the slopes 1.
RotationScale MeasureRotationScale(const std::vector<Rigid3>& estimated,
                                   const std::vector<Rigid3>& truth, std::size_t neighbours = 3);

}  // namespace sextant
