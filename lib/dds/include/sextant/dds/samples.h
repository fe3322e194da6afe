// What Sextant publishes over DDS, in Sextant's terms (the wire types are in idl/sextant.idl and
// stay inside the library).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "sextant/core/rigid3.h"

namespace sextant::dds {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

// Milliseconds spent per pipeline stage on one frame.
struct StageLatencies {
  float queue_ms = 0;    // capture to the start of extraction
  float extract_ms = 0;  // SIFT
  float match_ms = 0;    // 2D-3D matching
  float pose_ms = 0;     // RANSAC PnP and refinement
  float total_ms = 0;    // capture to publish
};

// The wire values are fixed (CameraPose_.state): 0 tracking, 1 weak, 2 lost.
enum class TrackingState : std::uint8_t { kTracking = 0, kWeak = 1, kLost = 2 };
std::string_view TrackingStateName(TrackingState state);  // "ok", "weak", "lost"

struct PoseSample {
  std::uint64_t frame = 0;
  std::int64_t stamp_ns = 0;  // capture time, CLOCK_REALTIME ns (header.stamp)
  double source_time_s = 0;   // the source's own clock (video position, device time)
  // The camera's pose in the publisher's frame_id (ROS convention: x_world = R * x_cam + t, so
  // the translation is the camera centre).
  Rigid3 world_from_cam;
  // 6x6 over (x, y, z, rotation about x, y, z) in ROS order; published row-major.
  Matrix6d covariance = Matrix6d::Zero();
  int inliers = 0;
  int matches = 0;
  int keypoints = 0;
  double rms_px = 0;  // reprojection RMS over the inliers
  TrackingState state = TrackingState::kLost;
  std::uint8_t mode = 0;  // 0 global matching, 1 guided by the previous pose
  StageLatencies latency;
};

// Indices of StatusSample::drops.
enum DropStage : std::size_t {
  kDropCapture = 0,
  kDropExtract = 1,
  kDropLocate = 2,
  kDropPublish = 3
};

struct StatusSample {
  std::string state;  // starting, tracking, lost, camera_lost, stalled, stopping
  std::string stalled_stage;
  std::string map_path;
  std::string map_id;          // the map in use
  std::string pending_map_id;  // loaded, waiting for a frame to be swapped in
  bool map_loading = false;    // a map is being read
  std::string source;          // the capture source's description
  std::string message;
  double fps = 0;
  double uptime_s = 0;
  std::uint64_t frames_captured = 0;
  std::uint64_t poses_published = 0;
  std::uint64_t skipped_frames = 0;
  std::array<std::uint64_t, 4> drops{};  // per stage, indexed by DropStage
};

// diagnostic_msgs/DiagnosticStatus levels (the wire values).
enum class DiagnosticLevel : std::uint8_t { kOk = 0, kWarn = 1, kError = 2, kStale = 3 };

// One DiagnosticStatus, published in a DiagnosticArray on rt/diagnostics.
struct DiagnosticsSample {
  std::int64_t stamp_ns = 0;  // CLOCK_REALTIME
  DiagnosticLevel level = DiagnosticLevel::kOk;
  std::string name;         // "sextant: <camera>"
  std::string message;      // one line: the state and why
  std::string hardware_id;  // the camera device or replay
  std::vector<std::pair<std::string, std::string>> values;
};

// A pose prior from rt/initialpose (RViz's "2D Pose Estimate"), already turned into the
// camera's pose in the map frame.
struct InitialPose {
  std::int64_t stamp_ns = 0;  // header.stamp
  Rigid3 world_from_cam;
  Matrix6d covariance = Matrix6d::Zero();  // as sent, of the pose the sender gave
};

}  // namespace sextant::dds
