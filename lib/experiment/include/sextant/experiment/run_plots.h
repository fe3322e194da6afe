// The picture of a run that people judge a tracker by: the estimated and true trajectories seen
// from above, and the rotation and centre errors over time with the lost frames marked.
#pragma once

#include <Eigen/Core>

#include <filesystem>
#include <string>
#include <vector>

#include "sextant/evaluation/evaluate_run.h"

namespace sextant {

// One frame of a run, in time order.
struct RunFrame {
  double time = 0;         // seconds (or the frame's index when the run has no clock)
  bool posed = false;      // the run gave it a pose
  bool has_truth = false;  // a ground truth lies close enough in time (or has its name)
  Eigen::Vector3d estimated_centre = Eigen::Vector3d::Zero();  // when posed
  Eigen::Vector3d true_centre = Eigen::Vector3d::Zero();       // when has_truth
  double rotation_error_deg = 0;                               // when posed and has_truth
  double centre_error_m = 0;
};

// The frames of an evaluated run (RunFrameList) with their poses, truths and errors. By time, a
// frame's pose is the one within 5 ms of its time (echo --tum keeps the frame's own stamp) and
// its truth the one within 20 ms; by name otherwise. Centres are aligned when the run was.
std::vector<RunFrame> RunFramesOf(const RunEvaluation& run);

// The longest stretch of a run without a pose, the figure a tracker's users feel: the time
// between two consecutive posed frames, or from the first frame to the first pose, or from the
// last pose to the last frame. A run that posed every frame has its frame period.
struct TrackingGap {
  double seconds = 0;
  double from = 0, to = 0;  // the frames' times at either end
  std::size_t lost = 0;     // frames without a pose in between
};
TrackingGap LongestTrackingGap(const std::vector<RunFrame>& frames);

// Writes trajectory, rotation_error and centre_error as PNG, SVG and JSON into `dir` (made if
// missing). "Above" is the plane of the truth's two main directions (PCA of its centres), since
// a world frame need not have a known up. `time_label` names the x axis of the error charts.
// Throws InputError when no frame has a ground truth.
void WriteRunPlots(const std::vector<RunFrame>& frames, const std::string& title,
                   const std::string& time_label, const std::filesystem::path& dir);

}  // namespace sextant
