#include "sextant/evaluation/evaluate_run.h"

#include <fmt/format.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "sextant/core/error.h"

namespace sextant {
namespace {

// Matching within 20 ms: the TUM tools' default association window.
constexpr double kMaxTimeDifference = 0.02;

// Timed estimates named after the truth entries nearest in time.
std::vector<PoseEntry> ReadTimedPoses(const std::filesystem::path& path, const RunEvaluation& run,
                                      const std::vector<std::string>& truth_names,
                                      std::vector<double>* times) {
  if (HasNoDataLines(path)) return {};  // nothing tracked
  if (!LooksLikeTumTrajectory(path)) {
    ThrowInputError(path,
                    "the truth is a TUM trajectory, so the poses must be one too "
                    "(timestamp tx ty tz qx qy qz qw)");
  }
  const std::vector<TimedPose> estimates = ReadTumTrajectory(path);
  for (const TimedPose& e : estimates) times->push_back(e.timestamp);
  return NamePosesByTime(estimates, run.truth_timed, truth_names, kMaxTimeDifference);
}

// The truth by name, and each tool's poses named.
void ReadPosesAndTruth(const RunEvaluationOptions& o, RunEvaluation* run,
                       std::vector<PoseEntry>* baseline) {
  run->timed = LooksLikeTumTrajectory(o.truth);
  if (run->timed) {
    run->truth_timed = ReadTumTrajectory(o.truth);
    std::vector<std::string> names;
    for (const TimedPose& t : run->truth_timed) {
      names.push_back(fmt::format("{:.6f}", t.timestamp));
      run->truth_by_name[names.back()] = t.cam_from_world;
    }
    run->ours.poses = ReadTimedPoses(o.poses, *run, names, &run->ours.times);
    std::vector<double> baseline_times;
    if (!o.baseline.empty()) *baseline = ReadTimedPoses(o.baseline, *run, names, &baseline_times);
    return;
  }
  for (const PosedCamera& c : ReadPosedCameras(o.truth)) {
    run->truth_by_name[c.name] = c.cam_from_world;
  }
  auto read = [](const std::filesystem::path& path) {
    return HasNoDataLines(path) ? std::vector<PoseEntry>{} : ReadPoseList(path);
  };
  run->ours.poses = read(o.poses);
  if (!o.baseline.empty()) *baseline = read(o.baseline);
}

std::size_t CountReportImages(const std::filesystem::path& report) {
  std::ifstream in(report);
  if (!in) ThrowInputError(report, "cannot open report");
  try {
    return nlohmann::json::parse(in).at("images").size();
  } catch (const nlohmann::json::exception& e) {
    ThrowInputError(report, fmt::format("not a locate report: {}", e.what()));
  }
}

}  // namespace

void RunEvaluationOptions::Check() const {
  if (poses.empty()) throw InputError("run evaluation: no poses given");
  if (truth.empty()) throw InputError("run evaluation: no ground truth given");
  if (sensor_offset && !align) throw InputError("run evaluation: sensor_offset needs align");
}

RunEvaluation EvaluateRun(const RunEvaluationOptions& o) {
  o.Check();
  RunEvaluation run;
  run.aligned = o.align;
  std::vector<PoseEntry> baseline_poses;
  ReadPosesAndTruth(o, &run, &baseline_poses);
  // A timed truth's entries are not frames: without a frame list, only the poses count.
  run.queried = run.timed ? run.ours.poses.size() : run.truth_by_name.size();
  run.frames_known = !run.timed;
  if (!o.frames.empty()) {
    run.frames = ReadFrameList(o.frames);
    run.queried = run.frames.size();
    run.frames_known = true;
  } else if (!o.report.empty()) {
    run.frames_known = true;
    run.queried = CountReportImages(o.report);
  }
  auto evaluate = [&](EvaluatedRun* r) {
    r->errors = EvaluatePoseList(r->poses, run.truth_by_name, o.align, o.sensor_offset);
    r->summary = SummarizeErrors(r->errors.errors, r->poses.size(), run.queried);
  };
  evaluate(&run.ours);
  if (!o.baseline.empty()) {
    run.baseline.emplace();
    run.baseline->poses = std::move(baseline_poses);
    evaluate(&*run.baseline);
  }
  return run;
}

std::vector<FrameEntry> RunFrameList(const RunEvaluation& run) {
  if (!run.frames.empty()) return run.frames;
  std::vector<FrameEntry> frames;
  for (std::size_t i = 0; i < run.ours.poses.size(); ++i) {
    frames.push_back({run.timed ? run.ours.times[i] : static_cast<double>(i),
                      run.ours.poses[i].name, run.timed});
  }
  return frames;
}

}  // namespace sextant
