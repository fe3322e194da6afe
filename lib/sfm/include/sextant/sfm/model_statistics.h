// What a reconstruction says about its own accuracy, measured before a map is built from it:
// how far its points reproject from the 2D points they were triangulated from, and how long
// its tracks are. A model bundle-adjusted from sharp stills reprojects within a few tenths of a
// pixel; one triangulated from given poses (a capture rig, KinectFusion) within 1-2 px, and the
// map builder's search radius has to follow.
#pragma once

#include <cstddef>

#include "sextant/sfm/reconstruction.h"

namespace sextant {

struct ModelStatistics {
  std::size_t points = 0;        // points with a track
  std::size_t observations = 0;  // track elements measured (in front of their camera)
  // Distance between a point's projection and the 2D point of its track, pixels.
  double reprojection_median_px = 0;
  double reprojection_mean_px = 0;
  double reprojection_p90_px = 0;
  double track_length_median = 0;
  double track_length_mean = 0;
  int image_width = 0;  // the largest image of the model
  int image_height = 0;

  bool HasReprojection() const { return observations > 0; }
};

// Reprojects every track element; elements whose image, camera or 2D point is missing, or that
// lie behind the camera, are left out of the figures.
ModelStatistics MeasureModel(const Reconstruction& reconstruction);

}  // namespace sextant
