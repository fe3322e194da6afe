// sextantd's configuration: config/sextant.yaml documents every option. Loading checks every
// field and names the file, line and field of the first problem; unknown keys are errors, so a
// typo never silently falls back to a default.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include "sextant/capture/replay.h"
#include "sextant/capture/v4l2.h"
#include "sextant/core/camera.h"
#include "sextant/dds/publisher.h"
#include "sextant/localize/localizer.h"
#include "sextant/pipeline/pipeline.h"

namespace sextant::daemon {

enum class SourceType : std::uint8_t { kV4l2, kReplay };

// The publisher's own options (dds.domain, frame_id, profiles, allow_lan, deadline_ms,
// pose_reliability; `camera` comes from camera_name) and what only the daemon does with them.
struct DdsConfig : dds::PublisherOptions {
  // Start the pipeline once this many pose readers have matched (deterministic replays and
  // tests), waiting at most wait_for_readers_s; 0: start at once.
  int wait_for_readers = 0;
  double wait_for_readers_s = 10;
};

// The daemon's replays behave like a camera unless told otherwise: late frames are dropped.
inline ReplayOptions DaemonReplayDefaults() {
  ReplayOptions options;
  options.drop_late = true;
  return options;
}

struct DaemonConfig {
  std::filesystem::path file;  // where it was read from (empty: defaults)
  std::string camera_name = "sextant";
  std::filesystem::path map;
  SourceType source = SourceType::kV4l2;
  V4l2Options v4l2;
  ReplayOptions replay = DaemonReplayDefaults();
  bool exit_at_end = true;  // replay without loop: stop when it ends
  // The intrinsics section (fx > 0): the camera, its size the source's; none: the map's
  // training camera (FrameCamera).
  std::optional<Camera> intrinsics;
  // extractor.implementation "map" (the default): extract what the map was built with
  // (ExtractorOptionsFromInfo); otherwise localizer.extractor, which the map must match.
  bool extractor_from_map = true;
  LocalizerOptions localizer;
  TrackingOptions tracking;
  PipelineOptions pipeline;
  // pipeline.drop_policy "auto" (the default): lossless for a replay paced "max", which has no
  // clock to keep up with, so every frame is tracked; newest_wins for a camera or a paced
  // replay. An explicit newest_wins or lossless is kept (ResolveDropPolicy sets
  // pipeline.policy).
  bool drop_policy_auto = true;
  // pipeline.extract_workers and extract_threads "auto" (the default): one worker of two
  // threads (the lowest latency).
  bool extraction_auto = true;
  DdsConfig dds;
  int status_period_ms = 1000;
  // SIGTERM: a stop that takes longer (a stage stuck in a driver or in DDS) is logged with what
  // it waits for and ends with exit code 1, rather than holding systemd until it kills.
  int stop_timeout_ms = 5000;
  std::string log_level = "info";

  // Cross-field checks and every component's Check(); throws InputError naming the field.
  void Check() const;
};

// Throws InputError "FILE:LINE: FIELD: problem" for a missing file, YAML syntax, an unknown key,
// a wrong type or a value out of range.
DaemonConfig LoadConfig(const std::filesystem::path& file);
// The same from text; `file` names it in errors and anchors relative paths.
DaemonConfig ParseConfig(const std::string& text, const std::filesystem::path& file);

// The command line's overrides of the file (empty / unset: keep the file's value).
struct Overrides {
  std::optional<std::filesystem::path> map, replay;
  std::optional<std::string> device;  // a V4L2 camera (or fake:...) instead of the config's source
  std::optional<std::string> fps;     // "N" or "max"
  std::optional<int> dds_domain;
  std::optional<std::string> camera_name;
  std::optional<std::string> log_level;
  std::optional<int> wait_for_readers;
};
// Throws InputError naming the option. Resolves the drop policy again (--fps max).
void ApplyOverrides(const Overrides& overrides, DaemonConfig* config);

// For --check-config: a replay of a video file decodes through the OpenCV codecs plugin, which
// must load. "" when the source has what it needs; else what is missing.
std::string CheckSourceDecoders(const DaemonConfig& config);
// pipeline.policy from drop_policy_auto, the source and its pacing; then the extraction's
// workers and threads from extraction_auto and the policy.
void ResolveDropPolicy(DaemonConfig* config);

}  // namespace sextant::daemon
