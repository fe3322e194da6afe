#include "sextant/evaluation/run_evaluation.h"

#include <fmt/format.h>

#include <cmath>
#include <cstdint>
#include <fstream>
#include <sstream>
#include <utility>

#include "sextant/core/alignment.h"
#include "sextant/core/error.h"
#include "sextant/core/statistics.h"

namespace sextant {

Rigid3 PoseListErrors::Aligned(const Rigid3& cam_from_world) const {
  const Rigid3 in_truth_frame = alignment.TransformPose(cam_from_world);
  return sensor_offset ? *sensor_offset * in_truth_frame : in_truth_frame;
}

PoseListErrors EvaluatePoseList(const std::vector<PoseEntry>& poses,
                                const std::map<std::string, Rigid3>& truth, bool align,
                                bool sensor_offset) {
  PoseListErrors result;
  std::vector<Eigen::Vector3d> estimated_centres, true_centres;
  std::vector<std::pair<const PoseEntry*, const Rigid3*>> evaluated;
  for (const PoseEntry& pose : poses) {
    const auto it = truth.find(pose.name);
    if (it == truth.end()) {
      result.without_truth.push_back(pose.name);
      continue;
    }
    evaluated.emplace_back(&pose, &it->second);
    estimated_centres.push_back(pose.cam_from_world.Centre());
    true_centres.push_back(it->second.Centre());
  }
  if (align && sensor_offset) {
    std::vector<Rigid3> estimated, true_poses;
    for (const auto& [pose, true_pose] : evaluated) {
      estimated.push_back(pose->cam_from_world);
      true_poses.push_back(*true_pose);
    }
    const SensorOffsetAlignment fit = AlignWithSensorOffset(estimated, true_poses);
    result.alignment = fit.world;
    result.sensor_offset = fit.truth_from_estimated;
  } else if (align) {
    result.alignment = AlignCentres(estimated_centres, true_centres);
  }
  for (const auto& [pose, true_pose] : evaluated) {
    const Rigid3 estimate = align ? result.Aligned(pose->cam_from_world) : pose->cam_from_world;
    result.errors.push_back({pose->name, ComparePoses(estimate, *true_pose)});
  }
  return result;
}

ErrorSummary SummarizeErrors(const std::vector<NamedPoseError>& errors, std::size_t registered,
                             std::size_t queried) {
  std::vector<double> rotation, translation, centre;
  for (const NamedPoseError& e : errors) {
    rotation.push_back(e.error.rotation_deg);
    translation.push_back(100 * e.error.translation_relative);
    centre.push_back(e.error.centre_m);
  }
  ErrorSummary s;
  s.registered = registered;
  s.registration_rate =
      queried > 0 ? static_cast<double>(registered) / static_cast<double>(queried) : 0;
  s.median_rotation_deg = Median(rotation);
  s.median_translation_percent = Median(translation);
  s.median_centre_m = Median(centre);
  return s;
}

std::vector<PoseEntry> NamePosesByTime(const std::vector<TimedPose>& estimates,
                                       const std::vector<TimedPose>& truth,
                                       const std::vector<std::string>& truth_names,
                                       double max_difference) {
  const std::vector<int> match = AssociateByTime(estimates, truth, max_difference);
  std::vector<PoseEntry> named;
  for (std::size_t i = 0; i < estimates.size(); ++i) {
    named.push_back({static_cast<std::uint32_t>(i + 1), estimates[i].cam_from_world, 1,
                     match[i] < 0 ? fmt::format("t={:.6f}", estimates[i].timestamp)
                                  : truth_names.at(static_cast<std::size_t>(match[i]))});
  }
  return named;
}

std::vector<FrameEntry> ReadFrameList(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) ThrowInputError(path, "cannot open the frame list");
  std::vector<FrameEntry> frames;
  std::string line;
  for (std::size_t line_number = 1; std::getline(in, line); ++line_number) {
    std::istringstream fields(line);
    std::vector<std::string> tokens;
    for (std::string t; fields >> t;) tokens.push_back(t);
    if (tokens.empty() || tokens[0][0] == '#') continue;
    FrameEntry f{static_cast<double>(frames.size()),
                 std::filesystem::path(tokens.back()).filename().string()};
    if (tokens.size() >= 2) {
      std::size_t used = 0;
      try {
        f.time = std::stod(tokens[0], &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != tokens[0].size() || !std::isfinite(f.time)) {
        ThrowInputError(path, line_number, fmt::format("'{}' is not a timestamp", tokens[0]));
      }
      f.has_time = true;
    }
    frames.push_back(std::move(f));
  }
  return frames;
}

}  // namespace sextant
