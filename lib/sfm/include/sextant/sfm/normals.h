// Normals for points that have none (sparse SfM points).
#pragma once

#include "sextant/sfm/reconstruction.h"

namespace sextant {

struct NormalEstimationOptions {
  NormalSource method = NormalSource::kPca;  // kPca or kViewDirection
  int num_neighbours = 12;                   // k of the k-nearest-neighbour PCA, >= 3
  // A PCA normal is kept only when the neighbourhood is flat enough: smallest eigenvalue over
  // the middle one below this. Otherwise the view direction is used for that point.
  double max_flatness_ratio = 0.5;
  void Check() const;  // throws InputError
};

// Fills rec->normals and rec->normal_source. Every normal is oriented toward the cameras that
// observe the point (its track), or toward all cameras when the track is empty.
void EstimateNormals(const NormalEstimationOptions& options, Reconstruction* rec);

}  // namespace sextant
