#include "sextant/experiment/run_plots.h"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <map>

#include "sextant/core/error.h"
#include "sextant/plot/chart.h"

namespace sextant {
namespace {

constexpr double kGap = std::numeric_limits<double>::quiet_NaN();

// For each frame, the index of its entry in `poses` by time within `window` seconds, or -1.
std::vector<int> ByTime(const std::vector<FrameEntry>& frames, const std::vector<TimedPose>& poses,
                        double window) {
  std::vector<TimedPose> frame_times;
  for (const FrameEntry& f : frames) frame_times.push_back({f.time, Rigid3{}});
  return AssociateByTime(frame_times, poses, window);
}

}  // namespace

TrackingGap LongestTrackingGap(const std::vector<RunFrame>& frames) {
  TrackingGap longest;
  std::size_t start = 0;  // the last posed frame, or the first frame
  for (std::size_t i = 1; i < frames.size(); ++i) {
    if (!frames[i].posed && i + 1 < frames.size()) continue;
    std::size_t lost = 0;
    for (std::size_t j = start; j <= i; ++j) lost += frames[j].posed ? 0 : 1;
    const TrackingGap gap{frames[i].time - frames[start].time, frames[start].time, frames[i].time,
                          lost};
    if (gap.seconds > longest.seconds) longest = gap;
    start = i;
  }
  return longest;
}

std::vector<RunFrame> RunFramesOf(const RunEvaluation& run) {
  const std::vector<FrameEntry> frames = RunFrameList(run);
  const std::vector<PoseEntry>& poses = run.ours.poses;
  std::map<std::string, const NamedPoseError*> errors_by_name;
  for (const NamedPoseError& e : run.ours.errors.errors) errors_by_name[e.name] = &e;
  std::map<std::string, const PoseEntry*> pose_by_name;
  for (const PoseEntry& p : poses) pose_by_name[p.name] = &p;
  std::vector<TimedPose> estimates;
  for (std::size_t i = 0; i < poses.size() && run.timed; ++i) {
    estimates.push_back({run.ours.times[i], poses[i].cam_from_world});
  }
  const std::vector<int> pose_of =
      run.timed ? ByTime(frames, estimates, 0.005) : std::vector<int>{};
  const std::vector<int> truth_of_frame =
      run.timed ? ByTime(frames, run.truth_timed, 0.02) : std::vector<int>{};
  std::vector<RunFrame> rows;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    RunFrame row;
    row.time = frames[i].time;
    const PoseEntry* pose = nullptr;
    const Rigid3* truth = nullptr;
    if (run.timed) {
      if (pose_of[i] >= 0) pose = &poses[static_cast<std::size_t>(pose_of[i])];
      if (truth_of_frame[i] >= 0) {
        truth = &run.truth_timed[static_cast<std::size_t>(truth_of_frame[i])].cam_from_world;
      }
    } else {
      if (const auto it = pose_by_name.find(frames[i].name); it != pose_by_name.end()) {
        pose = it->second;
      }
      if (const auto it = run.truth_by_name.find(frames[i].name); it != run.truth_by_name.end()) {
        truth = &it->second;
      }
    }
    if (pose != nullptr) {
      row.posed = true;
      row.estimated_centre =
          (run.aligned ? run.ours.errors.Aligned(pose->cam_from_world) : pose->cam_from_world)
              .Centre();
      if (const auto e = errors_by_name.find(pose->name); e != errors_by_name.end()) {
        row.rotation_error_deg = e->second->error.rotation_deg;
        row.centre_error_m = e->second->error.centre_m;
      }
    }
    if (truth != nullptr) {
      row.has_truth = true;
      row.true_centre = truth->Centre();
    }
    rows.push_back(row);
  }
  return rows;
}

void WriteRunPlots(const std::vector<RunFrame>& frames, const std::string& title,
                   const std::string& time_label, const std::filesystem::path& dir) {
  // The plane seen from above: the truth's two main directions.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  int truths = 0;
  for (const RunFrame& f : frames) {
    if (f.has_truth) mean += f.true_centre, ++truths;
  }
  if (truths == 0) throw InputError("plot: no frame has a ground truth to draw");
  mean /= truths;
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const RunFrame& f : frames) {
    if (f.has_truth) scatter += (f.true_centre - mean) * (f.true_centre - mean).transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> pca(scatter);
  const Eigen::Vector3d u = pca.eigenvectors().col(2), v = pca.eigenvectors().col(1);

  std::vector<double> truth_u, truth_v, estimate_u, estimate_v, lost_u, lost_v;
  std::vector<double> times, rotation, centre, lost_marks;
  int lost = 0;
  for (const RunFrame& f : frames) {
    if (f.has_truth) {
      truth_u.push_back(u.dot(f.true_centre - mean));
      truth_v.push_back(v.dot(f.true_centre - mean));
    }
    // The estimate breaks where frames were lost; the truth's path is marked there.
    estimate_u.push_back(f.posed ? u.dot(f.estimated_centre - mean) : kGap);
    estimate_v.push_back(f.posed ? v.dot(f.estimated_centre - mean) : kGap);
    const bool mark = !f.posed && f.has_truth;
    lost_u.push_back(mark ? u.dot(f.true_centre - mean) : kGap);
    lost_v.push_back(mark ? v.dot(f.true_centre - mean) : kGap);
    times.push_back(f.time);
    const bool measured = f.posed && f.has_truth;
    rotation.push_back(measured ? f.rotation_error_deg : kGap);
    centre.push_back(measured ? f.centre_error_m : kGap);
    lost_marks.push_back(f.posed ? kGap : 0.0);
    lost += !f.posed;
  }

  std::error_code error;
  std::filesystem::create_directories(dir, error);
  if (error) ThrowInputError(dir, "cannot create the plot folder: " + error.message());
  const std::string lost_name = fmt::format("lost ({} of {} frames)", lost, frames.size());
  plot::Chart trajectory;
  trajectory.title = title + ": trajectory seen from above";
  trajectory.x_label = "main direction of the truth (m)";
  trajectory.y_label = "second direction (m)";
  trajectory.width = 800;
  trajectory.height = 700;
  trajectory.series.push_back(plot::XYLineSeries("truth", truth_u, truth_v));
  trajectory.series.push_back(plot::XYLineSeries("estimate", estimate_u, estimate_v));
  if (lost > 0) {
    plot::Series marks = plot::XYLineSeries(lost_name, lost_u, lost_v);
    marks.markers = true;
    trajectory.series.push_back(marks);
  }
  plot::WriteChart(trajectory, dir / "trajectory", plot::ChartFormats::kPngAndSvg);

  auto over_time = [&](const std::vector<double>& values, const std::string& what,
                       const std::string& unit, const std::string& file) {
    plot::Chart chart;
    chart.title = title + ": " + what + " over time";
    chart.x_label = time_label;
    chart.y_label = what + " (" + unit + ")";
    chart.width = 1000;
    chart.height = 450;
    chart.series.push_back(plot::XYLineSeries(what, times, values));
    if (lost > 0) {
      plot::Series marks = plot::XYLineSeries(lost_name, times, lost_marks);
      marks.markers = true;
      chart.series.push_back(marks);
    }
    plot::WriteChart(chart, dir / file, plot::ChartFormats::kPngAndSvg);
  };
  over_time(rotation, "rotation error", "deg", "rotation_error");
  over_time(centre, "centre error", "m", "centre_error");
}

}  // namespace sextant
