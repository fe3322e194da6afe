// Sextant's DDS topic names. ROS 2 types go on ROS topics ("rt/" + the ROS name, so
// `ros2 topic echo /<camera>/pose` finds them); Sextant's own types on plain DDS topics.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace sextant::dds {

inline constexpr std::size_t kMaxCameraNameLength = 64;  // the IDL's string<64> key

// A ROS name token, [A-Za-z][A-Za-z0-9_]*, at most kMaxCameraNameLength characters; "all" is
// reserved (`sextant echo --camera all`).
bool IsValidCameraName(std::string_view camera);

enum class TopicKind {
  kPose,        // rt/<camera>/pose: geometry_msgs PoseStamped
  kPoseCov,     // rt/<camera>/pose_cov: geometry_msgs PoseWithCovarianceStamped
  kCameraPose,  // <camera>/camera_pose: sextant CameraPose (key: camera)
  kStatus,      // <camera>/status: sextant Status (key: camera)
};

std::string TopicName(TopicKind kind, std::string_view camera);

// The ROS topics every localizer shares (not prefixed by the camera).
inline constexpr std::string_view kTfTopic = "rt/tf";                    // tf2_msgs TFMessage
inline constexpr std::string_view kTfStaticTopic = "rt/tf_static";       // the same, latched
inline constexpr std::string_view kDiagnosticsTopic = "rt/diagnostics";  // DiagnosticArray
inline constexpr std::string_view kInitialPoseTopic = "rt/initialpose";  // PoseWithCovStamped
// rt/<camera>/map_points: sensor_msgs PointCloud2 of the map's keypoints.
std::string MapPointsTopic(std::string_view camera);

// The topics a program writes and reads: what its DDS-Security permissions grant, and no more.
struct TopicAccess {
  std::vector<std::string> publish;
  std::vector<std::string> subscribe;
};
// sextantd tracking these cameras (a rig's name counts as one): each one's pose, pose_cov,
// camera_pose, status and map_points, and rt/tf, rt/tf_static and rt/diagnostics; it reads
// rt/initialpose and rt/tf (odometry).
TopicAccess TrackerTopics(const std::vector<std::string>& cameras);
// `sextant echo`, `view` and `record` of these cameras: everything the tracker writes, read
// only. No camera: every camera's, by DDS-Security's wildcards (rt/*/pose).
TopicAccess ReaderTopics(const std::vector<std::string>& cameras);
// A tool that sets the tracker's pose, as RViz's "2D Pose Estimate": writes rt/initialpose.
TopicAccess InitialPoseTopics();

struct ParsedTopic {
  TopicKind kind = TopicKind::kCameraPose;
  std::string camera;  // the part before the suffix, without "rt/"
};
// The kind from the topic's suffix (/pose, /pose_cov, /camera_pose, /status) and the camera in
// front of it; nullopt when the suffix is none of these or the camera part is empty.
std::optional<ParsedTopic> ParseTopicName(std::string_view topic);

}  // namespace sextant::dds
