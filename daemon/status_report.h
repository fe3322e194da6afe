// sextantd's reports of itself: the state in one word, the status sample (rt/<camera>/status's
// Sextant type) and the diagnostics (diagnostic_msgs for ROS tools), made from what the main
// loop gathers each period. Making them publishes nothing, so that they are tested in process.
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>

#include "config.h"
#include "dds_sink.h"
#include "sextant/capture/frame_source.h"
#include "sextant/dds/publisher.h"
#include "sextant/dds/samples.h"
#include "sextant/pipeline/pipeline.h"

namespace sextant::daemon {

// What the reports are made of.
struct StatusInputs {
  std::optional<Stage> stalled;  // the stage stuck on one frame, if one is
  SourceState source_state = SourceState::kStreaming;
  std::string source;        // the source's description
  std::string source_error;  // its last error
  LastFrame last;
  std::optional<PipelineCounters> counters;  // none before the pipeline exists
  std::string map_id, pending_map_id, message;
  bool map_loading = false;
  double uptime_s = 0;
  // With a tf odometry frame configured: odometry samples received and tf updates skipped.
  std::optional<std::uint64_t> odometry_received, tf_skipped;
  // What the DDS readers accepted and refused (rt/initialpose, odometry), when it reads any.
  std::optional<dds::InputCounters> inputs;
};

// The state: "stalled", "camera_lost", "starting" (no pose yet), else the last pose's verdict
// ("ok", "weak", "lost").
std::string DaemonState(const StatusInputs& in);

class StatusReporter {
 public:
  using Clock = std::chrono::steady_clock;
  // Reports `camera` (its diagnostics' name); with several cameras its logs name it too.
  StatusReporter(const DaemonConfig& config, std::string camera)
      : config_(config),
        camera_(std::move(camera)),
        log_prefix_(config.cameras.size() > 1 ? camera_ + ": " : "") {}

  // The state of `in`, logged when it differs from the last one asked for (a stall once per
  // stage and stall).
  std::string State(const StatusInputs& in);
  // The status sample in `state` at `now`; the frame rate is the poses published since the
  // previous call, per second.
  dds::StatusSample Status(const std::string& state, const StatusInputs& in, Clock::time_point now);
  // The diagnostics in `state`: the level from the state, the figures as key/values.
  dds::DiagnosticsSample Diagnostics(const std::string& state, const StatusInputs& in) const;
  double fps() const { return fps_; }

 private:
  const DaemonConfig& config_;
  const std::string camera_;
  const std::string log_prefix_;
  std::string last_state_;
  std::string stall_logged_stage_;  // the stage whose stall was logged; empty: none
  double fps_ = 0;
  Clock::time_point last_report_{};
  std::uint64_t last_report_published_ = 0;
};

}  // namespace sextant::daemon
