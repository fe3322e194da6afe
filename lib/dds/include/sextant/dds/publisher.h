// Publishes one camera's poses and status over DDS (Fast DDS underneath, kept out of this header).
#pragma once

#include <filesystem>
#include <memory>
#include <string>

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

struct PublisherOptions {
  int domain = 0;                  // 0..kMaxDomainId
  std::string camera = "sextant";  // ROS name token (IsValidCameraName); prefixes every topic
  std::string frame_id = "map";    // header.frame_id of the poses, 1..64 characters
  // Fast DDS XML profiles file (config/dds/sextant-loopback.xml, sextant-lan.xml) defining the
  // profiles sextant_participant, sextant_pose_writer and sextant_status_writer. Empty: the
  // same loopback-only UDP settings, built in code.
  std::filesystem::path profiles;
  bool allow_lan = false;  // only with built-in settings: all interfaces instead of loopback
  int deadline_ms = 200;   // offered deadline of the pose writers (0: none); overrides profiles
  PoseReliability pose_reliability =
      PoseReliability::kProfile;  // overrides profiles unless kProfile
  void Check() const;             // throws InputError naming the field
};

class Publisher {
 public:
  // Creates the participant and the writers of rt/<camera>/pose, rt/<camera>/pose_cov,
  // <camera>/camera_pose and <camera>/status. Throws InputError (options, profiles file) or
  // IoError (DDS entities that cannot be created).
  static std::unique_ptr<Publisher> Create(const PublisherOptions& options);
  ~Publisher();  // deletes every entity and the participant
  Publisher(const Publisher&) = delete;
  Publisher& operator=(const Publisher&) = delete;

  // Writes the pose to its three topics; a lost frame (state kLost) only to <camera>/camera_pose,
  // so that the ROS topics carry real poses only. Call from one thread at a time. Allocates nothing
  // once warm (the samples are reused and the writers preallocate their history); false when a
  // writer refused the sample.
  bool PublishPose(const PoseSample& sample) noexcept;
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
