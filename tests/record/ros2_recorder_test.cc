// Ros2Recorder: schemas and channels made on first use, and the inputs it refuses.
#include "sextant/record/ros2_recorder.h"

#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <vector>

#include "sextant/core/error.h"
#include "sextant/record/ros2_schemas.h"
#include "sextant/testing/data.h"

namespace sextant::record {
namespace {

std::size_t Count(const std::string& haystack, const std::string& needle) {
  std::size_t n = 0;
  for (std::size_t at = haystack.find(needle); at != std::string::npos;
       at = haystack.find(needle, at + 1)) {
    ++n;
  }
  return n;
}

TEST(Ros2RecorderTest, OneSchemaPerTypeAndOneChannelPerTopic) {
  testing::ScratchDir dir;
  const std::vector<std::byte> cdr(16, std::byte{0});
  {
    Ros2Recorder recorder(dir / "run.mcap");
    recorder.Write("/a/pose", "geometry_msgs/msg/PoseStamped", cdr, 10, 0);
    recorder.Write("/b/pose", "geometry_msgs/msg/PoseStamped", cdr, 20, 15);
    recorder.Write("/a/pose", "geometry_msgs/msg/PoseStamped", cdr, 30, 25);
    EXPECT_EQ(recorder.message_count(), 3u);
    EXPECT_EQ(recorder.topic_count(), 2u);
    recorder.Close();
  }
  const std::string bytes = testing::ReadFile(dir / "run.mcap");
  const std::string definition = *Ros2MessageDefinition("geometry_msgs/msg/PoseStamped");
  // Once in the data section and once in the summary.
  EXPECT_EQ(Count(bytes, definition), 2u);
  EXPECT_EQ(Count(bytes, "offered_qos_profiles"), 4u);  // 2 channels, each twice
  EXPECT_NE(bytes.find("ros2msg"), std::string::npos);
  EXPECT_NE(bytes.find("cdr"), std::string::npos);
}

TEST(Ros2RecorderTest, UnknownTypeAndChangedTypeAreRefused) {
  testing::ScratchDir dir;
  Ros2Recorder recorder(dir / "run.mcap");
  const std::vector<std::byte> cdr(8, std::byte{0});
  EXPECT_THROW(recorder.Write("/x", "my_msgs/msg/Unknown", cdr, 1, 1), InputError);
  recorder.Write("/x", "sextant/msg/Status", cdr, 1, 1);
  EXPECT_THROW(recorder.Write("/x", "sextant/msg/CameraPose", cdr, 2, 2), InputError);
  EXPECT_EQ(recorder.message_count(), 1u);
}

TEST(Ros2SchemasTest, DependenciesFollowOnceEachTheRosbag2Way) {
  const std::string text = *Ros2MessageDefinition("geometry_msgs/msg/PoseWithCovarianceStamped");
  EXPECT_EQ(text.rfind("std_msgs/Header header\nPoseWithCovariance pose\n", 0), 0u) << text;
  const std::string separator = std::string(80, '=') + "\n";
  for (const char* dependency :
       {"std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/PoseWithCovariance",
        "geometry_msgs/Pose", "geometry_msgs/Point", "geometry_msgs/Quaternion"}) {
    EXPECT_EQ(Count(text, separator + "MSG: " + dependency + "\n"), 1u) << dependency;
  }
  EXPECT_EQ(Count(text, separator), 6u);
}

}  // namespace
}  // namespace sextant::record
