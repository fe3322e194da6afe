// The ROS 2 message definitions (ros2msg) of the types Sextant records, each with its
// dependencies appended the way rosbag2 writes them, so that Foxglove and `ros2 bag` decode the
// CDR without the ROS packages installed.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace sextant::record {

// The full definition of `type` ("geometry_msgs/msg/PoseStamped"); nullopt for a type not known
// here.
std::optional<std::string> Ros2MessageDefinition(std::string_view type);

// Every top-level type Ros2MessageDefinition knows, for the tests.
std::vector<std::string> KnownRos2Types();

}  // namespace sextant::record
