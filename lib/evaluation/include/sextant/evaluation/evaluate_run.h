// A whole run against its ground truth, as `sextant eval` compares them: the truth and the poses
// by image name (cameras_w2c.txt and images.txt lines) or by time (TUM trajectories), another
// tool's poses beside them, and what registration is counted against.
#pragma once

#include <cstddef>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "sextant/core/rigid3.h"
#include "sextant/evaluation/run_evaluation.h"

namespace sextant {

struct RunEvaluationOptions {
  std::filesystem::path poses;     // `sextant locate --out`, or a TUM trajectory
  std::filesystem::path truth;     // cameras_w2c.txt, or a TUM trajectory (groundtruth.txt)
  std::filesystem::path baseline;  // optional: another tool's poses in the same form
  std::filesystem::path frames;    // optional: the frames the run was given (ReadFrameList)
  std::filesystem::path report;    // optional: the locate JSON report (its "images" were queried)
  bool align = false;              // Sim(3)-align the poses to the truth first
  bool sensor_offset = false;      // with align: also remove a fixed sensor offset

  void Check() const;  // throws InputError naming the option
};

// One tool's poses and their errors.
struct EvaluatedRun {
  std::vector<PoseEntry> poses;  // timed ones named after the truth entry nearest in time
  std::vector<double> times;     // by time: each pose's timestamp
  PoseListErrors errors;
  ErrorSummary summary;
};

struct RunEvaluation {
  bool timed = false;                  // the truth is a TUM trajectory, and so are the poses
  bool aligned = false;                // the errors are after a Sim(3) alignment
  std::size_t queried = 0;             // what registration is counted against
  bool frames_known = false;           // `queried` counts frames (else only the poses themselves)
  std::vector<FrameEntry> frames;      // the frames given, else empty
  std::vector<TimedPose> truth_timed;  // by time: the truth
  // The truth by image name; by time, named by its timestamp ("%.6f").
  std::map<std::string, Rigid3> truth_by_name;
  EvaluatedRun ours;
  std::optional<EvaluatedRun> baseline;
};

// Reads and compares. Registration is counted against the frames given, else the locate
// report's images, else the truth's entries when they name images (a timed truth is sampled at
// its own rate, so then only the poses themselves are counted). An empty pose file is a run
// that tracked nothing. Throws InputError naming the file (or the option) that is wrong.
RunEvaluation EvaluateRun(const RunEvaluationOptions& options);

// The frames of the run in time order: the frames given, else its poses.
std::vector<FrameEntry> RunFrameList(const RunEvaluation& run);

}  // namespace sextant
