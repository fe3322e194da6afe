// Subscriber's SerializedCallback (what `sextant echo --mcap` records): ROS names, and the CDR
// with its encapsulation header, laid out as ROS 2 expects (domain 114).
#include <gtest/gtest.h>

#include <cstring>
#include <mutex>
#include <thread>
#include <vector>

#include "dds_test_util.h"
#include "sextant/dds/publisher.h"
#include "sextant/dds/subscriber.h"

namespace sextant::dds {
namespace {

using namespace std::chrono_literals;

double DoubleAt(const std::vector<std::byte>& cdr, std::size_t offset) {
  double v = 0;
  EXPECT_LE(offset + sizeof v, cdr.size());
  if (offset + sizeof v <= cdr.size()) std::memcpy(&v, cdr.data() + offset, sizeof v);
  return v;
}

TEST(SerializedTest, PoseAndStatusArriveAsCdrWithTheirRosNames) {
  PublisherOptions publisher_options;
  publisher_options.domain = 114;
  publisher_options.camera = "ser_cam";
  publisher_options.frame_id = "fountain";
  const auto publisher = Publisher::Create(publisher_options);
  StatusSample status;
  status.state = "tracking";
  ASSERT_TRUE(publisher->PublishStatus(status));

  std::mutex mutex;
  std::vector<SerializedSample> samples;
  std::vector<std::int64_t> stamps_seen_typed;  // to check the order: serialized first
  std::size_t serialized_before_typed = 0;
  auto on_serialized = [&](const SerializedSample& s) {
    std::lock_guard lock(mutex);
    samples.push_back(s);
  };
  SubscriberOptions options;
  options.domain = 114;
  options.camera = "ser_cam";
  testing::Inbox inbox;
  const auto subscriber = Subscriber::Create(
      options,
      [&](const ReceivedPose& r) {
        std::lock_guard lock(mutex);
        stamps_seen_typed.push_back(r.pose.stamp_ns);
        serialized_before_typed = samples.size();
      },
      inbox.StatusSink(), on_serialized);
  SubscriberOptions pose_options;
  pose_options.domain = 114;
  pose_options.topic = "rt/ser_cam/pose";
  pose_options.reliable = true;
  const auto pose_subscriber = Subscriber::Create(
      pose_options, [](const ReceivedPose&) {}, {}, on_serialized);

  std::vector<PoseSample> sent;
  const auto have_all = [&] {
    std::lock_guard lock(mutex);
    int pose = 0, camera_pose = 0, status_count = 0;
    for (const SerializedSample& s : samples) {
      pose += s.topic == "rt/ser_cam/pose";
      camera_pose += s.topic == "ser_cam/camera_pose";
      status_count += s.topic == "ser_cam/status";
    }
    return pose >= 3 && camera_pose >= 3 && status_count >= 1;
  };
  for (std::uint64_t frame = 3; !have_all() && frame < 3000; frame += 3) {  // frame % 3 == 0:
    sent.push_back(testing::MakePose(frame));                               // tracking, so on
    publisher->PublishPose(sent.back());                                    // every topic
    std::this_thread::sleep_for(5ms);
  }
  ASSERT_TRUE(have_all());

  std::lock_guard lock(mutex);
  EXPECT_GE(serialized_before_typed, 1u);
  for (const SerializedSample& s : samples) {
    SCOPED_TRACE(s.topic);
    ASSERT_GE(s.cdr.size(), 4u);
    // CDR little endian, XCDR1 (final types), as ROS 2 writes it.
    EXPECT_EQ(s.cdr[0], std::byte{0});
    EXPECT_EQ(s.cdr[1], std::byte{1});
    EXPECT_GT(s.receive_realtime_ns, 0);
    EXPECT_GT(s.source_realtime_ns, 0);
    if (s.topic == "ser_cam/status") {
      EXPECT_EQ(s.ros_topic, "/ser_cam/status");
      EXPECT_EQ(s.ros_type, "sextant/msg/Status");
    } else if (s.topic == "ser_cam/camera_pose") {
      EXPECT_EQ(s.ros_topic, "/ser_cam/camera_pose");
      EXPECT_EQ(s.ros_type, "sextant/msg/CameraPose");
    } else {
      ASSERT_EQ(s.topic, "rt/ser_cam/pose");
      EXPECT_EQ(s.ros_topic, "/ser_cam/pose");
      EXPECT_EQ(s.ros_type, "geometry_msgs/msg/PoseStamped");
      // header.stamp (8), frame_id "fountain" (4 + 9), padding to 8: position.x at 24 (+4).
      std::int32_t sec = 0;
      std::memcpy(&sec, s.cdr.data() + 4, 4);
      bool found = false;
      for (const PoseSample& p : sent) {
        if (p.stamp_ns / 1'000'000'000 != sec) continue;
        if (DoubleAt(s.cdr, 28) != p.world_from_cam.translation.x()) continue;
        EXPECT_EQ(DoubleAt(s.cdr, 36), p.world_from_cam.translation.y());
        EXPECT_EQ(DoubleAt(s.cdr, 76), p.world_from_cam.rotation.w());
        found = true;
      }
      EXPECT_TRUE(found) << "no published pose matches the CDR";
      EXPECT_EQ(s.cdr.size(), 4u + 24 + 7 * 8);
    }
  }
}

}  // namespace
}  // namespace sextant::dds
