// A run's poses against a ground truth: the errors of each pose, their medians, and the frames
// the run was given (`sextant eval`, the benches and the experiments).
#pragma once

#include <cstddef>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "sextant/core/rigid3.h"
#include "sextant/core/sim3.h"
#include "sextant/evaluation/pose_error.h"
#include "sextant/evaluation/pose_list.h"
#include "sextant/evaluation/tum_trajectory.h"

namespace sextant {

struct NamedPoseError {
  std::string name;
  PoseError error;
};

struct PoseListErrors {
  std::vector<NamedPoseError> errors;      // the poses that have a truth, in the list's order
  std::vector<std::string> without_truth;  // the names of those that have none
  Similarity3 alignment;                   // estimate -> truth; identity unless aligned
  // With a sensor offset: truth_cam_from_world = sensor_offset * aligned estimate.
  std::optional<Rigid3> sensor_offset;
  // An estimate in the truth's frame, as it was compared.
  Rigid3 Aligned(const Rigid3& cam_from_world) const;
};

// The error of every pose that has a truth of the same name (cam_from_world), after a Sim(3)
// alignment of all of them when `align`. Poses without a truth (motion capture has gaps) are
// listed, not failed. Throws InputError when `align` has fewer than 3 non-collinear centres.
// `sensor_offset` (with align) also removes a fixed offset between the tracked camera and the
// truth's sensor (AlignWithSensorOffset).
PoseListErrors EvaluatePoseList(const std::vector<PoseEntry>& poses,
                                const std::map<std::string, Rigid3>& truth, bool align,
                                bool sensor_offset = false);

struct ErrorSummary {
  std::size_t registered = 0;      // poses given, with or without a truth
  double registration_rate = 0;    // registered / queried; 0 when nothing was queried
  double median_rotation_deg = 0;  // NaN when no pose had a truth
  double median_translation_percent = 0;
  double median_centre_m = 0;
};
ErrorSummary SummarizeErrors(const std::vector<NamedPoseError>& errors, std::size_t registered,
                             std::size_t queried);

// Timed estimates as named poses: each takes the name of the truth entry nearest in time within
// `max_difference` seconds, or "t=<its time>" when none is, so that it is counted as a pose
// without truth. `truth_names[i]` names `truth[i]`; `truth` sorted by time.
std::vector<PoseEntry> NamePosesByTime(const std::vector<TimedPose>& estimates,
                                       const std::vector<TimedPose>& truth,
                                       const std::vector<std::string>& truth_names,
                                       double max_difference);

// One line of the frames a run was given: a TUM rgb.txt line (`timestamp path`) or a line of an
// image list (`path`); what registration is counted against.
struct FrameEntry {
  double time = 0;   // the rgb.txt timestamp, else the line's index
  std::string name;  // the image's file name
  bool has_time = false;
};
// Throws InputError naming the file and line of a bad timestamp.
std::vector<FrameEntry> ReadFrameList(const std::filesystem::path& path);

}  // namespace sextant
