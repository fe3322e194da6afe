#include "status_report.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <vector>

#include "sextant/core/clock.h"
#include "sextant/core/statistics.h"
#include "sextant/dds/topics.h"

namespace sextant::daemon {

std::string DaemonState(const StatusInputs& in) {
  if (in.stalled) return "stalled";
  if (in.source_state == SourceState::kReopening) return "camera_lost";
  if (in.last.published == 0) return "starting";
  return std::string(dds::TrackingStateName(in.last.state));
}

std::string StatusReporter::State(const StatusInputs& in) {
  const std::string state = DaemonState(in);
  if (in.stalled) {
    const std::string stage(StageName(*in.stalled));
    // Once per stage and stall: a slow frame in one stage may run into a stall of the next.
    if (stall_logged_stage_ != stage) {
      spdlog::error("{}the {} stage has been stuck on one frame for more than {} ms", log_prefix_,
                    stage, config_.pipeline.stall_timeout_ms);
      stall_logged_stage_ = stage;
    }
  } else {
    stall_logged_stage_.clear();
  }
  if (state != last_state_) {
    if (state == "camera_lost" || state == "stalled") {
      spdlog::warn("{}state: {}{}", log_prefix_, state,
                   in.source_error.empty() ? "" : " (" + in.source_error + ")");
    } else {
      spdlog::info("{}state: {}", log_prefix_, state);
    }
    last_state_ = state;
  }
  return state;
}

dds::StatusSample StatusReporter::Status(const std::string& state, const StatusInputs& in,
                                         Clock::time_point now) {
  const double seconds = std::chrono::duration<double>(now - last_report_).count();
  if (last_report_.time_since_epoch().count() != 0 && seconds > 0) {
    fps_ = static_cast<double>(in.last.published - last_report_published_) / seconds;
  }
  last_report_ = now;
  last_report_published_ = in.last.published;
  dds::StatusSample status;
  status.state = state;
  if (in.stalled) status.stalled_stage = std::string(StageName(*in.stalled));
  status.map_path = config_.map.string();
  status.map_id = in.map_id;
  status.pending_map_id = in.pending_map_id;
  status.map_loading = in.map_loading;
  status.source = in.source;
  status.message = in.message;
  status.fps = fps_;
  status.uptime_s = in.uptime_s;
  if (in.counters) {
    status.frames_captured = in.counters->stages[0].processed;
    status.skipped_frames = in.counters->read_skipped;
    for (int i = 0; i < kNumStages; ++i) status.drops[i] = in.counters->stages[i].dropped;
  }
  status.poses_published = in.last.published;
  return status;
}

dds::DiagnosticsSample StatusReporter::Diagnostics(const std::string& state,
                                                   const StatusInputs& in) const {
  dds::DiagnosticsSample d;
  d.stamp_ns = RealtimeNs();
  d.name = "sextant: " + camera_;
  d.hardware_id = in.source;
  // The states are the status's: the last verdict (ok, weak, lost) or the daemon's own.
  if (state == "ok") {
    d.level = dds::DiagnosticLevel::kOk;
    d.message = "tracking";
  } else if (state == "weak" || state == "starting" || state == "stopping") {
    d.level = dds::DiagnosticLevel::kWarn;
    d.message = state == "weak" ? "tracking with few inliers" : state;
  } else {
    d.level = dds::DiagnosticLevel::kError;
    const std::string stage = in.stalled ? std::string(StageName(*in.stalled)) : "?";
    d.message = state == "stalled"       ? "the " + stage + " stage is stuck"
                : state == "camera_lost" ? "camera lost: " + in.source_error
                                         : "lost: no pose";
  }
  const auto recent_count =
      static_cast<std::ptrdiff_t>(std::min<std::uint64_t>(in.last.published, LastFrame::kRecent));
  const std::vector<double> recent(in.last.recent_total_ms.begin(),
                                   in.last.recent_total_ms.begin() + recent_count);
  const double p50 = recent.empty() ? 0 : Percentile(recent, 50);
  const double p99 = recent.empty() ? 0 : Percentile(recent, 99);
  std::uint64_t drops = 0;
  if (in.counters) {
    for (const auto& stage : in.counters->stages) drops += stage.dropped;
  }
  d.values = {
      {"state", state},
      {"inliers", std::to_string(in.last.inliers)},
      {"fps", fmt::format("{:.1f}", fps_)},
      {"latency_p50_ms", fmt::format("{:.1f}", p50)},
      {"latency_p99_ms", fmt::format("{:.1f}", p99)},
      {"drops", std::to_string(drops)},
      {"poses_published", std::to_string(in.last.published)},
      {"map_id", in.map_id},
      {"map", config_.map.string()},
      {"camera_device", d.hardware_id},
  };
  if (in.odometry_received) {
    d.values.emplace_back("odometry_received", std::to_string(*in.odometry_received));
  }
  if (in.tf_skipped) d.values.emplace_back("tf_skipped", std::to_string(*in.tf_skipped));
  if (in.inputs) {
    for (const auto& [name, count] : in.inputs->Named()) {
      d.values.emplace_back(name, std::to_string(count));
    }
  }
  return d;
}

}  // namespace sextant::daemon
