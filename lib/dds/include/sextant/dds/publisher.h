// Publishes one camera's poses and status over DDS (Fast DDS underneath, kept out of this header).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "sextant/dds/participant.h"
#include "sextant/dds/samples.h"

namespace sextant::dds {

inline constexpr int kMaxDomainId = 232;  // the RTPS port mapping's last domain

// Reliability of the pose writers. RELIABLE matches every reader, ROS 2's default (reliable)
// subscriptions included, but Fast DDS 2.9's reliable writer allocates inside write().
// BEST_EFFORT publishes with no allocation at all, and matches only best-effort readers (ROS 2's
// SensorDataQoS, `ros2 topic echo --qos-reliability best_effort`): DDS never pairs a reliable
// reader with a best-effort writer.
enum class PoseReliability {
  kProfile,  // what the profiles file says (the built-in settings: reliable)
  kReliable,
  kBestEffort,
};

// The TF tree a localizer publishes (REP 105). Without odometry: map -> camera on rt/tf, and
// with a base_frame the static camera -> base on rt/tf_static. With odom_frame and base_frame:
// map -> odom on rt/tf, composed with the odom -> base that odometry publishes on rt/tf, and
// the static base -> camera, so the tree stays map -> odom -> base -> camera.
struct TfOptions {
  // Whose poses the publisher's samples are. A rig's body publishes map -> base (or map -> odom
  // with odometry) and each of its cameras only the static base -> camera, since its pose
  // follows from the body's and a frame has one parent.
  enum class Role : std::uint8_t {
    kCamera,     // a camera tracked alone: the trees above
    kRigCamera,  // a camera of a rig: base -> camera on rt/tf_static only (needs base_frame)
    kRigBody,    // the rig: its frame is base_frame, base_from_camera is the identity
  };
  Role role = Role::kCamera;
  bool publish = true;
  std::string camera_frame;  // empty: <camera>_optical_frame (REP 103: z forward, y down)
  std::string odom_frame;    // empty: no odometry (then map -> camera)
  std::string base_frame;    // empty: no base (needed with odom_frame)
  Rigid3 base_from_camera;   // where the camera sits on the base (the static transform)
  // Odometry this much older than a frame is still used (extrapolated as constant); older
  // odometry skips the frame's map -> odom.
  double max_odom_age_s = 0.2;
  void Check() const;  // throws InputError naming the field
  std::string CameraFrame(const std::string& camera) const;
};

// Bounds on what a publisher reads from the network: rt/initialpose and the odometry (odom ->
// base) on rt/tf. A sample outside them is refused and counted (InputCounters); docs/daemon.md,
// "Network inputs", lists every check. Times are against CLOCK_REALTIME, as ROS stamps are.
struct InputCheckOptions {
  // A stamp later than now by more than this is refused (both inputs; a zero stamp, as
  // `ros2 topic pub` sends, is in the past and passes for an initial pose). Seconds, >= 0.
  double max_future_s = 0.5;
  // An initial pose that passes every check but comes less than this after the last accepted
  // one is refused (too_soon): a flood of valid poses moves the tracker at most this often.
  // Seconds, >= 0 (0: every valid pose is taken).
  double initial_pose_min_interval_s = 0.5;
  // An initial pose farther than this outside the axis-aligned box of the map's points
  // (Publisher::SetMapBounds) is refused. Metres, > 0.
  double map_margin_m = 5.0;
  // Odometry stamped earlier than now by more than this is refused. Seconds, > 0.
  double max_odom_past_s = 5.0;
  // Odometry that moves from the last accepted sample faster than these is a jump and is
  // refused. The time between the two is taken as at least kMinJumpIntervalS, so that two
  // samples with (almost) the same stamp may still differ a little. m/s and rad/s, > 0.
  double max_odom_speed_mps = 5.0;
  double max_odom_turn_rate_rps = 6.0;
  static constexpr double kMinJumpIntervalS = 0.05;
  void Check() const;  // throws InputError naming the field (dds.inputs.<name>)
};

// What the readers took and refused, per reason, since the publisher was made. The names in
// Named() are the keys of the daemon's diagnostics.
struct InputCounters {
  // rt/initialpose
  std::uint64_t initial_pose_accepted = 0;
  std::uint64_t initial_pose_not_finite = 0;      // NaN or inf in the pose or covariance
  std::uint64_t initial_pose_bad_quaternion = 0;  // | |q| - 1 | > kMaxQuaternionError
  std::uint64_t initial_pose_bad_covariance = 0;  // negative diagonal, not symmetric, not PSD
  std::uint64_t initial_pose_wrong_frame = 0;     // header.frame_id is not the map's
  std::uint64_t initial_pose_outside_map = 0;     // beyond the map's box and map_margin_m
  std::uint64_t initial_pose_future_stamp = 0;    // beyond max_future_s
  std::uint64_t initial_pose_too_soon = 0;        // within initial_pose_min_interval_s
  // odom -> base on rt/tf (other transforms are not Sextant's and are not counted)
  std::uint64_t odometry_accepted = 0;
  std::uint64_t odometry_not_finite = 0;
  std::uint64_t odometry_bad_quaternion = 0;
  std::uint64_t odometry_future_stamp = 0;
  std::uint64_t odometry_old_stamp = 0;     // older than max_odom_past_s
  std::uint64_t odometry_out_of_order = 0;  // older than the last accepted sample
  std::uint64_t odometry_jump = 0;          // faster than the speed or turn-rate bound
  std::uint64_t initial_pose_refused() const;
  std::uint64_t odometry_refused() const;
  // ("initial_pose_accepted", n), ... in the order above; allocates (not for the frame path).
  std::vector<std::pair<std::string, std::uint64_t>> Named() const;
};

// A quaternion whose norm is farther from 1 than this is refused; a nearer one is normalised.
inline constexpr double kMaxQuaternionError = 1e-2;

struct PublisherOptions {
  int domain = 0;                  // 0..kMaxDomainId
  std::string camera = "sextant";  // ROS name token (IsValidCameraName); prefixes every topic
  std::string frame_id = "map";    // header.frame_id of the poses, 1..64 characters
  // Fast DDS XML profiles file (config/dds/sextant-loopback.xml, sextant-lan.xml) defining the
  // profiles sextant_participant, sextant_pose_writer and sextant_status_writer. Empty: the
  // same loopback-only UDP settings, built in code.
  std::filesystem::path profiles;
  bool allow_lan = false;        // only with built-in settings: all interfaces instead of loopback
  std::string discovery_server;  // as ParticipantOptions::discovery_server
  std::optional<security::EnclaveFiles> enclave;  // as ParticipantOptions::enclave
  int deadline_ms = 200;  // offered deadline of the pose writers (0: none); overrides profiles
  PoseReliability pose_reliability =
      PoseReliability::kProfile;  // overrides profiles unless kProfile
  TfOptions tf;
  // Read rt/initialpose (PoseWithCovarianceStamped in frame_id; the base's pose when
  // tf.base_frame is set, else the camera's) for TakeInitialPose.
  bool read_initial_pose = true;
  bool publish_diagnostics = true;  // the rt/diagnostics writer
  bool publish_map_points = true;   // the rt/<camera>/map_points writer
  InputCheckOptions inputs;         // the checks of rt/initialpose and the odometry
  void Check() const;               // throws InputError naming the field
};

class Publisher {
 public:
  // Creates a participant of its own and the writers of rt/<camera>/pose, rt/<camera>/pose_cov,
  // <camera>/camera_pose and <camera>/status. Throws InputError (options, profiles file) or
  // IoError (DDS entities that cannot be created).
  static std::unique_ptr<Publisher> Create(const PublisherOptions& options);
  // The same on a participant that other cameras' publishers share; its domain, profiles,
  // allow_lan, discovery_server and enclave must be those of `options` (InputError otherwise).
  static std::unique_ptr<Publisher> Create(const PublisherOptions& options,
                                           std::shared_ptr<Participant> participant);
  ~Publisher();  // deletes this camera's entities, and the participant when it was the last
  Publisher(const Publisher&) = delete;
  Publisher& operator=(const Publisher&) = delete;

  // Writes the pose to its three topics and its transform to rt/tf; a lost frame (state kLost)
  // only to <camera>/camera_pose, so that the ROS topics carry real poses only. Call from one
  // thread at a time. Allocates nothing once warm with best-effort writers (the samples are
  // reused and the writers preallocate their history); false when a writer refused the sample.
  bool PublishPose(const PoseSample& sample) noexcept;
  // One DiagnosticStatus in a DiagnosticArray on rt/diagnostics (reliable, volatile). Not for
  // the per-frame path: copies the strings.
  bool PublishDiagnostics(const DiagnosticsSample& diagnostics) noexcept;
  // The map's keypoints as a PointCloud2 (x, y, z float32) in frame_id on
  // rt/<camera>/map_points (reliable, transient local: a late RViz still gets it). Call when a
  // map comes into use; allocates.
  bool PublishMapPoints(const std::vector<Eigen::Vector3d>& points) noexcept;
  // The newest initial pose accepted since the last call (any one thread), as the camera's
  // pose in frame_id; false when none came. Refused poses (InputCheckOptions) never show here.
  bool TakeInitialPose(InitialPose* pose);
  // The box of the map's points, which initial poses must lie within (grown by
  // inputs.map_margin_m). Until the first call, no initial pose is refused for its position.
  // Call when a map comes into use (takes the readers' lock; not for the frame path).
  void SetMapBounds(const Eigen::Vector3d& min, const Eigen::Vector3d& max);
  // What the readers accepted and refused so far (relaxed atomics; any thread).
  InputCounters input_counters() const;
  // Odometry transforms (odom -> base) accepted, and frames whose map -> odom was skipped for
  // want of odometry at their time.
  std::uint64_t odometry_received() const;
  std::uint64_t tf_skipped() const;
  // Writes <camera>/status (RELIABLE, TRANSIENT_LOCAL, KEEP_LAST 1: a late joiner gets the last
  // one). Not for the per-frame path: copies the strings. Call from one thread at a time (it may
  // be another than PublishPose's).
  bool PublishStatus(const StatusSample& status) noexcept;
  // Waits up to `seconds` until every matched reader has acknowledged the last status (before
  // the participant goes away at shutdown); false at the timeout.
  bool FlushStatus(double seconds) noexcept;

  // Readers matched now on the busiest of the pose topics (pose, pose_cov, camera_pose).
  int matched_pose_readers() const;
  const PublisherOptions& options() const;

 private:
  struct Impl;
  explicit Publisher(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace sextant::dds
