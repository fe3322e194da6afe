// Publishes one camera's poses and status over DDS (Fast DDS underneath, kept out of this header).
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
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
  // The newest initial pose received since the last call (any one thread), as the camera's
  // pose in frame_id; false when none came. A pose in another frame is logged and dropped.
  bool TakeInitialPose(InitialPose* pose);
  // Odometry transforms (odom -> base) received, and frames whose map -> odom was skipped for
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
