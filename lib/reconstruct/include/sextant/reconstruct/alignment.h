// Giving a reconstruction in COLMAP's arbitrary frame metres and a world: a similarity to known
// camera positions, or a scale from one known distance.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "sextant/reconstruct/frame_selection.h"
#include "sextant/sfm/reconstruction.h"

namespace sextant::reconstruct {

struct AlignmentResult {
  std::string method;       // "poses FILE" or "distance A,B"
  std::size_t matched = 0;  // images used
  double scale = 1;
  double rms_residual_m = 0;  // camera centres after alignment against the given ones
  double max_residual_m = 0;
  double rms_residual_deg = 0;  // orientations after alignment (poses only)
  double max_residual_deg = 0;
  // The model's turns between neighbouring frames against the given ones (poses only; see
  // evaluation/rotation_scale.h): pan and tilt scaled alone point to a focal length that is off.
  double pan_tilt_scale = 1;
  double roll_scale = 1;
  std::size_t turn_pairs = 0;  // 0: not measured
};

// Maps every point and camera of `model` by x -> s R x + t.
void ApplySimilarity(double scale, const Eigen::Matrix3d& rotation,
                     const Eigen::Vector3d& translation, Reconstruction* model);

// `poses`: a TUM trajectory (world_from_cam); images are matched to it by their frame's
// timestamp (within 10 ms), and the similarity fits their centres and orientations
// (AlignPoses). Needs 3 matched, non-collinear centres; throws InputError.
AlignmentResult AlignToTrajectory(const std::filesystem::path& poses,
                                  const std::vector<SelectedFrame>& frames, Reconstruction* model);

// Scales about the origin so that images `a` and `b` have centres `metres` apart.
AlignmentResult ScaleToDistance(const std::string& a, const std::string& b, double metres,
                                Reconstruction* model);

}  // namespace sextant::reconstruct
