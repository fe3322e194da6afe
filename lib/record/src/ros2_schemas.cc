#include "sextant/record/ros2_schemas.h"

#include <algorithm>
#include <set>

namespace sextant::record {
namespace {

struct Definition {
  std::string_view type;  // package/Name, as rosbag2 names a dependency after "MSG: "
  std::string_view text;  // the .msg file (comments left out)
  std::vector<std::string_view> dependencies;
  bool top_level;  // a type a channel carries (KnownRos2Types)
};

// ROS 2 Humble's definitions of the standard types, and Sextant's own mirroring
// idl/sextant.idl field by field (string<64> -> string<=64, octet -> uint8, long -> int32).
const std::vector<Definition>& Definitions() {
  static const std::vector<Definition> definitions = {
      {"builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n", {}, false},
      {"std_msgs/Header",
       "builtin_interfaces/Time stamp\nstring frame_id\n",
       {"builtin_interfaces/Time"},
       false},
      {"geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z\n", {}, false},
      {"geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z\n", {}, false},
      {"geometry_msgs/Quaternion",
       "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
       {},
       false},
      {"geometry_msgs/Pose",
       "Point position\nQuaternion orientation\n",
       {"geometry_msgs/Point", "geometry_msgs/Quaternion"},
       false},
      {"geometry_msgs/PoseStamped",
       "std_msgs/Header header\nPose pose\n",
       {"std_msgs/Header", "geometry_msgs/Pose"},
       true},
      {"geometry_msgs/PoseWithCovariance",
       "Pose pose\nfloat64[36] covariance\n",
       {"geometry_msgs/Pose"},
       false},
      {"geometry_msgs/PoseWithCovarianceStamped",
       "std_msgs/Header header\nPoseWithCovariance pose\n",
       {"std_msgs/Header", "geometry_msgs/PoseWithCovariance"},
       true},
      {"geometry_msgs/Transform",
       "Vector3 translation\nQuaternion rotation\n",
       {"geometry_msgs/Vector3", "geometry_msgs/Quaternion"},
       false},
      {"geometry_msgs/TransformStamped",
       "std_msgs/Header header\nstring child_frame_id\nTransform transform\n",
       {"std_msgs/Header", "geometry_msgs/Transform"},
       false},
      {"tf2_msgs/TFMessage",
       "geometry_msgs/TransformStamped[] transforms\n",
       {"geometry_msgs/TransformStamped"},
       true},
      {"diagnostic_msgs/KeyValue", "string key\nstring value\n", {}, false},
      {"diagnostic_msgs/DiagnosticStatus",
       "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\n"
       "byte level\nstring name\nstring message\nstring hardware_id\nKeyValue[] values\n",
       {"diagnostic_msgs/KeyValue"},
       false},
      {"diagnostic_msgs/DiagnosticArray",
       "std_msgs/Header header\nDiagnosticStatus[] status\n",
       {"std_msgs/Header", "diagnostic_msgs/DiagnosticStatus"},
       true},
      {"sensor_msgs/PointField",
       "uint8 INT8=1\nuint8 UINT8=2\nuint8 INT16=3\nuint8 UINT16=4\nuint8 INT32=5\n"
       "uint8 UINT32=6\nuint8 FLOAT32=7\nuint8 FLOAT64=8\n"
       "string name\nuint32 offset\nuint8 datatype\nuint32 count\n",
       {},
       false},
      {"sensor_msgs/PointCloud2",
       "std_msgs/Header header\nuint32 height\nuint32 width\nPointField[] fields\n"
       "bool is_bigendian\nuint32 point_step\nuint32 row_step\nuint8[] data\nbool is_dense\n",
       {"std_msgs/Header", "sensor_msgs/PointField"},
       true},
      {"sextant/StageLatencies",
       "float32 queue_ms\nfloat32 extract_ms\nfloat32 match_ms\nfloat32 pose_ms\n"
       "float32 total_ms\n",
       {},
       false},
      {"sextant/CameraPose",
       "string<=64 camera\nstring<=64 frame_id\nuint64 frame\nbuiltin_interfaces/Time stamp\n"
       "float64 source_time_s\ngeometry_msgs/Pose pose\nfloat64[36] covariance\nint32 inliers\n"
       "int32 matches\nint32 keypoints\nfloat64 rms_px\nuint8 state\nuint8 mode\n"
       "StageLatencies latency\n",
       {"builtin_interfaces/Time", "geometry_msgs/Pose", "sextant/StageLatencies"},
       true},
      {"sextant/Status",
       "string<=64 camera\nstring state\nstring stalled_stage\nstring map_path\nstring map_id\n"
       "string source\nfloat64 fps\nuint64 frames_captured\nuint64 poses_published\n"
       "uint64[4] drops\nuint64 skipped_frames\nfloat64 uptime_s\nstring message\n"
       "string pending_map_id\nbool map_loading\n",
       {},
       true},
  };
  return definitions;
}

const Definition* Find(std::string_view type) {
  for (const Definition& d : Definitions()) {
    if (d.type == type) return &d;
  }
  return nullptr;
}

// Depth first, each dependency once, in the order the fields name them.
void AppendDependencies(const Definition& d, std::set<std::string_view>* seen, std::string* out) {
  for (std::string_view name : d.dependencies) {
    if (!seen->insert(name).second) continue;
    const Definition* dependency = Find(name);
    *out +=
        std::string(80, '=') + "\nMSG: " + std::string(name) + "\n" + std::string(dependency->text);
    AppendDependencies(*dependency, seen, out);
  }
}

// "geometry_msgs/msg/PoseStamped" -> "geometry_msgs/PoseStamped".
std::string WithoutMsg(std::string_view type) {
  std::string name(type);
  const std::size_t at = name.find("/msg/");
  if (at != std::string::npos) name.erase(at, 4);
  return name;
}

}  // namespace

std::optional<std::string> Ros2MessageDefinition(std::string_view type) {
  const Definition* d = Find(WithoutMsg(type));
  if (d == nullptr || !d->top_level || type.find("/msg/") == std::string_view::npos) {
    return std::nullopt;
  }
  std::string text(d->text);
  std::set<std::string_view> seen;
  AppendDependencies(*d, &seen, &text);
  return text;
}

std::vector<std::string> KnownRos2Types() {
  std::vector<std::string> types;
  for (const Definition& d : Definitions()) {
    if (!d.top_level) continue;
    std::string name(d.type);
    name.insert(name.find('/'), "/msg");
    types.push_back(name);
  }
  return types;
}

}  // namespace sextant::record
