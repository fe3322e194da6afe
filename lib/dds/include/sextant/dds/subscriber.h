// Receives Sextant's poses and status: the subscriber behind `sextant echo`.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "sextant/dds/samples.h"
#include "sextant/security/enclave.h"

namespace sextant::dds {

struct ReceivedPose {
  std::string camera;  // from the rich sample's key, else from the topic name
  std::string topic;
  std::string frame_id;
  PoseSample pose;
  std::int64_t receive_realtime_ns = 0;  // CLOCK_REALTIME when the sample arrived
  // false: from a plain ROS topic; only frame, stamp_ns, world_from_cam (and the covariance
  // from pose_cov) are filled.
  bool rich = false;
};

struct SubscriberOptions {
  int domain = 0;  // 0..kMaxDomainId
  // One camera (a valid camera name) or empty for all: readers are then created for every
  // writer of the rich type discovered on a topic <camera>/camera_pose (and <camera>/status).
  std::string camera;
  // An explicit DDS topic (no leading '/': the ROS topic /cam/pose is rt/cam/pose); its type
  // follows from its suffix (/pose, /pose_cov, /camera_pose, /status). Overrides camera.
  std::string topic;
  std::filesystem::path profiles;  // as PublisherOptions::profiles (participant profile only)
  std::optional<security::EnclaveFiles> enclave;  // as ParticipantOptions::enclave
  // As ParticipantOptions::discovery_server. For all cameras (no camera, no topic) the
  // participant is a SUPER_CLIENT: a CLIENT hears only of writers on topics it reads.
  std::string discovery_server;
  bool reliable = false;  // RELIABLE pose readers instead of BEST_EFFORT
  // With a serialized callback (recordings) and no explicit topic: also read the ROS context
  // of the cameras, rt/tf, rt/tf_static, rt/diagnostics and rt/<camera>/map_points, so that a
  // recording shows the map and the frames. They reach only the serialized callback.
  bool ros_context = false;
  void Check() const;  // throws InputError naming the field
};

// A sample as it travels: for recordings (MCAP, ROS bags), which store the CDR as is.
struct SerializedSample {
  std::string topic;      // the DDS topic: rt/cam/pose, cam/camera_pose
  std::string ros_topic;  // its ROS name: /cam/pose, /cam/camera_pose
  std::string ros_type;   // geometry_msgs/msg/PoseStamped, sextant/msg/CameraPose
  // The CDR with its 4-byte encapsulation header (re-serialized from the sample taken, the same
  // bytes for these final types).
  std::vector<std::byte> cdr;
  std::int64_t receive_realtime_ns = 0;  // CLOCK_REALTIME when the sample arrived
  std::int64_t source_realtime_ns = 0;   // the writer's source timestamp; 0 when unknown
};

using PoseCallback = std::function<void(const ReceivedPose&)>;
using StatusCallback = std::function<void(const std::string& camera, const StatusSample&)>;
using SerializedCallback = std::function<void(const SerializedSample&)>;
// A camera's map as it publishes it on rt/<camera>/map_points (PointCloud2): x, y, z float32
// per point in frame_id.
using MapPointsCallback = std::function<void(const std::string& camera, const std::string& frame_id,
                                             const std::vector<float>& xyz)>;

// What a Subscriber hands over; empty callbacks read nothing of theirs.
struct SubscriberCallbacks {
  PoseCallback pose;  // required
  StatusCallback status;
  SerializedCallback serialized;
  // Each camera's map points (latched: a subscriber that comes late still gets them). Not with
  // an explicit topic.
  MapPointsCallback map_points;
};

class Subscriber {
 public:
  // The callbacks run on Fast DDS's threads, one sample at a time per topic, possibly
  // concurrently across topics. Without on_status no status topic is read. on_serialized, when
  // given, gets every sample of every topic read, just before its typed callback. Throws
  // InputError or IoError.
  static std::unique_ptr<Subscriber> Create(const SubscriberOptions& options, PoseCallback on_pose,
                                            StatusCallback on_status = {},
                                            SerializedCallback on_serialized = {});
  static std::unique_ptr<Subscriber> Create(const SubscriberOptions& options,
                                            SubscriberCallbacks callbacks);
  ~Subscriber();  // no callback runs after it returns
  Subscriber(const Subscriber&) = delete;
  Subscriber& operator=(const Subscriber&) = delete;

  int readers() const;  // readers created so far (grows in all-cameras mode)

 private:
  struct Impl;
  explicit Subscriber(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace sextant::dds
