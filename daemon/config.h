// sextantd's configuration: config/sextant.yaml documents every option. Loading checks every
// field and names the file, line and field of the first problem; unknown keys are errors, so a
// typo never silently falls back to a default.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "sextant/capture/replay.h"
#include "sextant/capture/v4l2.h"
#include "sextant/core/camera.h"
#include "sextant/core/rigid3.h"
#include "sextant/dds/publisher.h"
#include "sextant/localize/localizer.h"
#include "sextant/pipeline/frame_sets.h"
#include "sextant/pipeline/pipeline.h"
#include "sextant/security/enclave.h"

namespace sextant::daemon {

enum class SourceType : std::uint8_t { kV4l2, kReplay };

// The publisher's own options (dds.domain, frame_id, profiles, allow_lan, discovery_server,
// deadline_ms, pose_reliability; `camera` comes from camera_name) and what only the daemon does
// with them.
struct DdsConfig : dds::PublisherOptions {
  // Start the pipeline once this many pose readers have matched (deterministic replays and
  // tests), waiting at most wait_for_readers_s; 0: start at once.
  int wait_for_readers = 0;
  double wait_for_readers_s = 10;
  // dds.security: which enclave, as ROS 2 chooses it (the ROS_SECURITY_* variables fill in
  // what is not set); ResolveSecurity turns it into PublisherOptions::enclave.
  security::SecurityOptions security;
};

// The daemon's replays behave like a camera unless told otherwise: late frames are dropped.
inline ReplayOptions DaemonReplayDefaults() {
  ReplayOptions options;
  options.drop_late = true;
  return options;
}

// One camera: its name (the topics' prefix), its frame source, its lens and where it sits on
// the body. The config's top level describes one camera; a `cameras:` list describes several.
struct CameraConfig {
  std::string name = "sextant";
  SourceType source = SourceType::kV4l2;
  V4l2Options v4l2;
  ReplayOptions replay = DaemonReplayDefaults();
  bool exit_at_end = true;  // replay without loop: this camera's end lets the daemon stop
  // The intrinsics section (fx > 0): the camera, its size the source's; none: the map's
  // training camera (FrameCamera).
  std::optional<Camera> intrinsics;
  std::string camera_frame;  // tf.camera_frame; empty: <name>_optical_frame
  Rigid3 base_from_camera;   // tf.camera_in_base: the mounting on the body
  std::string field;         // where it was configured, for errors: "" (top level) or "cameras[1]."
};

// rig: the cameras localized as one body (docs/daemon.md, "Rig mode"): one pose per frame set
// on the rig's topics (rt/<name>/pose, ...) and TF map -> tf.base_frame (or map -> odom), each
// camera's pose following from it through its camera_in_base.
struct RigConfig {
  std::string name = "rig";
  double sync_window_ms = 5;  // frames whose capture times are this close make one frame set
  double max_wait_ms = 50;    // a set waits at most this long for a camera late or gone
  void Check() const;         // throws InputError naming the field
};

struct DaemonConfig {
  std::filesystem::path file;  // where it was read from (empty: defaults)
  std::filesystem::path map;
  // At least one; one map, one DDS participant and one pipeline per camera.
  std::vector<CameraConfig> cameras = {CameraConfig{}};
  std::optional<RigConfig> rig;  // the cameras as one body; none: each camera alone
  // extractor.implementation "map" (the default): extract what the map was built with
  // (ExtractorOptionsFromInfo); otherwise localizer.extractor, which the map must match.
  bool extractor_from_map = true;
  // extractor.first_octave given: the frames are extracted from it. Otherwise, from the map's
  // extractor but never on the doubled image (TrackerExtractorOptions): a map built at -1
  // serves the tracker at 0.
  bool first_octave_given = false;
  LocalizerOptions localizer;
  TrackingOptions tracking;
  // As configured; PipelineFor resolves it for each camera.
  PipelineOptions pipeline;
  // pipeline.drop_policy "auto" (the default): lossless for a replay paced "max", which has no
  // clock to keep up with, so every frame is tracked; newest_wins for a camera or a paced
  // replay. An explicit newest_wins or lossless is kept.
  bool drop_policy_auto = true;
  // pipeline.extract_workers and extract_threads "auto" (the default): the cores shared out
  // between the cameras (PipelineFor).
  bool extraction_auto = true;
  // The publisher's options shared by every camera; camera, tf.camera_frame and
  // tf.base_from_camera are each camera's (PublisherOptionsFor).
  DdsConfig dds;
  int status_period_ms = 1000;
  // SIGTERM: a stop that takes longer (a stage stuck in a driver or in DDS) is logged with what
  // it waits for and ends with exit code 1, rather than holding systemd until it kills.
  int stop_timeout_ms = 5000;
  std::string log_level = "info";

  // Cross-field checks and every component's Check(); throws InputError naming the field.
  void Check() const;
};

// A camera's pipeline: drop_policy auto from its source and pacing; extraction auto shares
// the machine's cores (up to two per camera, at least one) between the cameras: with a clock
// (a camera, a paced replay) one worker of those threads (the lowest latency), without one (a
// replay at max) that many workers of one thread (the most frames per second).
PipelineOptions PipelineFor(const DaemonConfig& config, const CameraConfig& camera);
// A camera's DDS publisher: the shared options with its name and frames (in a rig: the static
// base -> camera only, and the rig reads the initial pose and publishes the map).
dds::PublisherOptions PublisherOptionsFor(const DaemonConfig& config, const CameraConfig& camera);
// The rig's own publisher: its name, its frame the base.
dds::PublisherOptions RigPublisherOptions(const DaemonConfig& config);
// The rig's frame sets from its options.
FrameSetOptions FrameSetsFor(const DaemonConfig& config);

// Throws InputError "FILE:LINE: FIELD: problem" for a missing file, YAML syntax, an unknown key,
// a wrong type or a value out of range.
DaemonConfig LoadConfig(const std::filesystem::path& file);
// The same from text; `file` names it in errors and anchors relative paths.
DaemonConfig ParseConfig(const std::string& text, const std::filesystem::path& file);

// A camera of the command line: each --replay or --device starts one; --camera-name names
// the one before it (a name before any source names the first).
struct CameraOverride {
  std::optional<std::filesystem::path> replay;
  std::optional<std::string> device;  // a V4L2 camera (or fake:...)
  std::optional<std::string> name;
};

// The command line's overrides of the file (empty / unset: keep the file's value).
struct Overrides {
  std::optional<std::filesystem::path> map;
  // Sources replace the config's cameras, in order: each new camera starts from the config's
  // camera at its position (the last one past the end). A name alone renames the only camera.
  std::vector<CameraOverride> cameras;
  std::optional<std::string> fps;  // "N" or "max"
  std::optional<int> dds_domain;
  std::optional<std::string> discovery_server;  // instead of dds.discovery_server
  std::optional<std::string> log_level;
  std::optional<int> wait_for_readers;
  std::optional<std::string> enclave;  // --enclave: dds.security.enclave
};
// Throws InputError naming the option.
void ApplyOverrides(const Overrides& overrides, DaemonConfig* config);

// The enclave sextantd runs with (default /sextant/sextantd), checked, into config->dds.enclave;
// a warning when permissive and none was found. Throws InputError naming the variable, field
// or file: sextantd then stops before it joins the network.
std::string ResolveSecurity(DaemonConfig* config);

// For --check-config: a replay of a video file decodes through the OpenCV codecs plugin, which
// must load. "" when every camera's source has what it needs; else what is missing.
std::string CheckSourceDecoders(const DaemonConfig& config);

}  // namespace sextant::daemon
