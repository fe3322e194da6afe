// Sextant's Fast DDS publisher to a Cyclone DDS reader (tests/dds/cyclone_ros_peer.c, built
// from the same IDL with idlc) in another process, on loopback: the ROS 2 naming (rt/ topic,
// geometry_msgs::msg::dds_::PoseStamped_, no key, final/XCDR1) is what makes them match.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <sstream>
#include <thread>

#include "dds_test_util.h"
#include "sextant/dds/publisher.h"

namespace sextant::dds {
namespace {

using namespace std::chrono_literals;

struct ListenerLine {
  std::string frame_id;
  std::int64_t stamp_ns = 0;
  double p[3] = {};
  double q[4] = {};  // x y z w
};

bool ParseLine(const std::string& text, ListenerLine* line) {
  std::istringstream in(text);
  std::int64_t sec = 0, nanosec = 0;
  in >> line->frame_id >> sec >> nanosec >> line->p[0] >> line->p[1] >> line->p[2] >> line->q[0] >>
      line->q[1] >> line->q[2] >> line->q[3];
  line->stamp_ns = sec * 1'000'000'000 + nanosec;
  return !in.fail();
}

// A Cyclone reader of `reliability` ("reliable" or "best_effort") on rt/cyc/pose gets poses
// from a Sextant publisher whose pose writers are `writers`, each field as sent.
void ExpectCycloneReaderGetsPoses(int domain, const std::string& reliability,
                                  PoseReliability writers) {
  constexpr int kCount = 10;
  const std::string uri =
      "CYCLONEDDS_URI=file://" + testing::ConfigFile("cyclone-loopback.xml").string();
  testing::Child listener({CYCLONE_ROS_PEER, std::to_string(domain), "pose", "rt/cyc/pose",
                           std::to_string(kCount), "10", reliability},
                          {uri});
  std::string line;
  ASSERT_TRUE(listener.ReadLine(&line, 5s))
      << "the Cyclone listener did not start: " << listener.ReadAllStderr();
  ASSERT_EQ(line, "ready");

  PublisherOptions options;
  options.domain = domain;
  options.camera = "cyc";
  options.frame_id = "fountain";
  options.profiles = testing::LoopbackProfile();
  options.pose_reliability = writers;
  const auto start = std::chrono::steady_clock::now();
  const auto publisher = Publisher::Create(options);
  ASSERT_TRUE(testing::WaitFor([&] { return publisher->matched_pose_readers() >= 1; }, 5s))
      << "the Cyclone reader never matched";
  std::cout
      << "[ measure  ] Cyclone reader matched "
      << std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count()
      << " ms after the publisher was created\n";

  // The reader's own side of the match may come a little later, so publish until it has
  // printed kCount samples, and check each printed one against what was sent.
  std::vector<PoseSample> sent;
  std::vector<ListenerLine> got;
  std::thread reader([&] {
    std::string text;
    while (static_cast<int>(got.size()) < kCount && listener.ReadLine(&text, 5s)) {
      ListenerLine parsed;
      if (ParseLine(text, &parsed)) got.push_back(parsed);
    }
  });
  std::atomic<bool> done{false};
  std::thread watcher([&] {
    reader.join();
    done = true;
  });
  const auto end = std::chrono::steady_clock::now() + 8s;
  for (std::uint64_t frame = 1; !done && std::chrono::steady_clock::now() < end; ++frame) {
    sent.push_back(testing::MakePose(frame));
    EXPECT_TRUE(publisher->PublishPose(sent.back()));
    std::this_thread::sleep_for(10ms);
  }
  watcher.join();
  EXPECT_EQ(listener.Wait(5s), 0) << listener.ReadAllStderr();
  ASSERT_EQ(static_cast<int>(got.size()), kCount);

  std::size_t next = 0;  // samples arrive in order, maybe after skipping early ones
  for (const ListenerLine& g : got) {
    while (next < sent.size() && sent[next].stamp_ns != g.stamp_ns) ++next;
    ASSERT_LT(next, sent.size()) << "a sample that was not sent, or out of order: " << g.stamp_ns;
    const PoseSample& s = sent[next];
    EXPECT_EQ(g.frame_id, "fountain");
    EXPECT_EQ(g.p[0], s.world_from_cam.translation.x());
    EXPECT_EQ(g.p[1], s.world_from_cam.translation.y());
    EXPECT_EQ(g.p[2], s.world_from_cam.translation.z());
    EXPECT_EQ(g.q[0], s.world_from_cam.rotation.x());
    EXPECT_EQ(g.q[1], s.world_from_cam.rotation.y());
    EXPECT_EQ(g.q[2], s.world_from_cam.rotation.z());
    EXPECT_EQ(g.q[3], s.world_from_cam.rotation.w());
  }
}

TEST(CycloneInteropTest, CycloneReaderGetsSextantPoses) {
  ExpectCycloneReaderGetsPoses(125, "reliable", PoseReliability::kProfile);
}

// dds.pose_reliability: best_effort, the publishing that allocates nothing, still reaches a
// best-effort reader of another DDS implementation.
TEST(CycloneInteropTest, BestEffortCycloneReaderGetsBestEffortPoses) {
  ExpectCycloneReaderGetsPoses(127, "best_effort", PoseReliability::kBestEffort);
}

TEST(CycloneInteropTest, ListenerTimesOutWithoutAPublisher) {
  const std::string uri =
      "CYCLONEDDS_URI=file://" + testing::ConfigFile("cyclone-loopback.xml").string();
  testing::Child listener({CYCLONE_ROS_PEER, "126", "pose", "rt/nobody/pose", "1", "0.5"}, {uri});
  EXPECT_EQ(listener.Wait(5s), 1);
  EXPECT_NE(listener.ReadAllStderr().find("timeout"), std::string::npos);
}

}  // namespace
}  // namespace sextant::dds
