// sextantd as a ROS 2 node sees it, on the scene's video: tf, diagnostics and the map's points
// read by a Cyclone DDS peer (tests/dds/cyclone_ros_peer.c), and an initial pose from it that
// localizes a camera on a map that global matching cannot use. Domains 155..156.
#include <sstream>

#include "daemon_fixture.h"
#include "sextant/map/map_file.h"

namespace sextant {
namespace {

using namespace std::chrono_literals;

class RosDaemonTest : public DaemonTest {
 protected:
  // A Cyclone peer (its output in the log file `name`), ready.
  std::unique_ptr<testing::Process> StartPeer(const std::string& name,
                                              std::vector<std::string> args) {
    setenv("CYCLONEDDS_URI",
           ("file://" + (source_ / "config/dds/cyclone-loopback.xml").string()).c_str(), 1);
    args.insert(args.begin(), CYCLONE_ROS_PEER);
    auto peer = std::make_unique<testing::Process>(args, scratch_.path() / name);
    unsetenv("CYCLONEDDS_URI");
    EXPECT_TRUE(WaitFor([&] { return peer->Log().find("ready") != std::string::npos; }, 10s))
        << peer->Log();
    return peer;
  }

  static std::vector<std::string> Lines(const std::string& text) {
    std::vector<std::string> lines;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);) {
      if (line != "ready" && line != "sent" && !line.empty()) lines.push_back(line);
    }
    return lines;
  }
};

TEST_F(RosDaemonTest, TfDiagnosticsAndTheMapReachRosTools) {
  constexpr int kDomain = 155;
  constexpr int kTransforms = 20;
  const std::string domain = std::to_string(kDomain);
  auto tf = StartPeer("tf.log", {domain, "tf", "rt/tf", std::to_string(kTransforms), "60"});
  // Reads until killed: a sanitizer build says "starting" for seconds before it tracks.
  auto diagnostics = StartPeer("diagnostics.log", {domain, "diagnostics", "100000", "120"});
  Subscribe(kDomain, "ros");
  auto daemon = Start(WriteConfig(kDomain, "ros", true));
  const std::optional<int> listened = tf->Wait(60s);
  ASSERT_TRUE(listened.has_value()) << tf->Log();
  EXPECT_EQ(*listened, 0) << tf->Log() << daemon->Log();
  EXPECT_TRUE(WaitFor(
      [&] { return diagnostics->Log().find("\n0 sextant: ros|tracking|") != std::string::npos; },
      30s))
      << "no OK status while tracking:\n"
      << diagnostics->Log();
  diagnostics->Signal(SIGKILL);
  // Opened after the daemon published it: the map is latched.
  auto cloud = StartPeer("cloud.log", {domain, "cloud", "rt/ros/map_points", "20"});
  ASSERT_EQ(cloud->Wait(30s).value_or(-1), 0) << cloud->Log();
  daemon->Signal(SIGTERM);
  EXPECT_EQ(daemon->Wait(10s).value_or(-1), 0) << daemon->Log();

  // Each transform is map -> camera at a true camera pose of the video.
  const std::vector<Rigid3> truth = ReadWorldFromCam(scene_ / "desk/video/groundtruth.txt");
  int transforms = 0;
  for (const std::string& line : Lines(tf->Log())) {
    std::istringstream in(line);
    std::string parent, child;
    long sec = 0, nanosec = 0;
    Eigen::Vector3d t;
    double q[4];
    ASSERT_TRUE(in >> parent >> child >> sec >> nanosec >> t.x() >> t.y() >> t.z() >> q[0] >>
                q[1] >> q[2] >> q[3])
        << line;
    ++transforms;
    EXPECT_EQ(parent, "map");
    EXPECT_EQ(child, "ros_optical_frame");
    EXPECT_GT(sec, 1'600'000'000) << "stamped with the capture time";
    const Eigen::Quaterniond rotation(q[3], q[0], q[1], q[2]);
    const bool near = std::any_of(truth.begin(), truth.end(), [&](const Rigid3& p) {
      return (p.translation - t).norm() < 0.01 && p.rotation.angularDistance(rotation) < 0.01;
    });
    EXPECT_TRUE(near) << "a transform far from every true pose: " << line;
  }
  EXPECT_EQ(transforms, kTransforms);

  // Diagnostics: a named status with the figures a ROS monitor shows.
  const std::vector<std::string> statuses = Lines(diagnostics->Log());
  ASSERT_FALSE(statuses.empty()) << diagnostics->Log();
  bool tracking = false;
  for (const std::string& status : statuses) {
    EXPECT_NE(status.find(" sextant: ros|"), std::string::npos) << status;
    for (const char* key : {"state=", "inliers=", "fps=", "latency_p50_ms=", "latency_p99_ms=",
                            "drops=", "map_id=", "camera_device="}) {
      EXPECT_NE(status.find(key), std::string::npos) << key << " missing in " << status;
    }
    EXPECT_NE(status.find("rgb.txt"), std::string::npos) << "the device is the replay: " << status;
    tracking = tracking || status.rfind("0 sextant: ros|tracking|", 0) == 0;
  }
  EXPECT_TRUE(tracking) << "no OK status while tracking:\n" << diagnostics->Log();

  const KeypointMap map = ReadMap(map_);
  const std::vector<std::string> clouds = Lines(cloud->Log());
  ASSERT_EQ(clouds.size(), 1u) << cloud->Log();
  std::istringstream in(clouds[0]);
  std::string frame, fields;
  std::size_t width = 0, height = 0, step = 0;
  Eigen::Vector3d first, last;
  ASSERT_TRUE(in >> frame >> width >> height >> step >> fields >> first.x() >> first.y() >>
              first.z() >> last.x() >> last.y() >> last.z());
  EXPECT_EQ(frame, "map");
  EXPECT_EQ(width, map.size());
  EXPECT_EQ(height, 1u);
  EXPECT_EQ(step, 12u);
  EXPECT_EQ(fields, "x:0:7,y:4:7,z:8:7");
  EXPECT_LT((first - map.positions.front()).norm(), 1e-5);
  EXPECT_LT((last - map.positions.back()).norm(), 1e-5);
}

// The map holds the scene twice, 20 m apart: global matching finds two equal candidates for
// every keypoint and localizes nothing. RViz's "2D Pose Estimate" (here the Cyclone peer's
// rt/initialpose) near the truth makes sextantd match near it, and it tracks from then on.
TEST_F(RosDaemonTest, AnInitialPoseLocalizesOnARepeatedMap) {
  constexpr int kDomain = 156;
  KeypointMap map = ReadMap(map_);
  const std::size_t n = map.size();
  for (std::size_t i = 0; i < n; ++i) {
    map.positions.push_back(map.positions[i] + Eigen::Vector3d(20, 0, 0));
    map.normals.push_back(map.normals[i]);
    map.num_visible.push_back(map.num_visible[i]);
    map.num_detected.push_back(map.num_detected[i]);
    const std::uint32_t begin = map.descriptor_offsets[i], end = map.descriptor_offsets[i + 1];
    map.descriptors.insert(map.descriptors.end(), map.descriptors.begin() + begin * kDescriptorSize,
                           map.descriptors.begin() + end * kDescriptorSize);
    map.descriptor_offsets.push_back(map.descriptor_offsets.back() + (end - begin));
    const std::uint32_t o_begin = map.observation_offsets[i],
                        o_end = map.observation_offsets[i + 1];
    map.observations.insert(map.observations.end(), map.observations.begin() + o_begin,
                            map.observations.begin() + o_end);
    map.observation_offsets.push_back(map.observation_offsets.back() + (o_end - o_begin));
  }
  map.forest = {};  // the daemon builds the trees for the doubled rows
  WriteMap(map, map_);

  // The video's first frame, over and over: the camera stands still where the truth says.
  const std::filesystem::path still = scratch_.path() / "still";
  std::filesystem::create_directories(still);
  std::string first;
  {
    std::ifstream list(scene_ / "desk/video/rgb.txt");
    for (std::string line; std::getline(list, line);) {
      if (line.empty() || line[0] == '#') continue;
      std::istringstream fields(line);
      double stamp = 0;
      fields >> stamp >> first;
      break;
    }
  }
  ASSERT_FALSE(first.empty());
  for (int i = 0; i < 200; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "%04d.png", i);
    std::filesystem::copy_file(scene_ / "desk/video" / first, still / name);
  }
  const std::string source = "source:\n  type: replay\n  replay:\n    path: " + still.string() +
                             "\n    pacing: fixed\n    fps: 15\n    loop: true\n";
  Subscribe(kDomain, "twin");
  auto daemon = Start(WriteConfig(kDomain, "twin", true, "", source));
  ASSERT_TRUE(WaitFor([&] { return received_.pose_count() >= 10; }, 60s)) << daemon->Log();
  {
    std::lock_guard lock(received_.mutex);
    for (const dds::ReceivedPose& p : received_.poses) {
      ASSERT_EQ(p.pose.state, dds::TrackingState::kLost)
          << "global matching localized a frame on the repeated map";
    }
  }

  const Rigid3 truth = ReadWorldFromCam(scene_ / "desk/video/groundtruth.txt").front();
  // 3 cm and about a degree off.
  const Eigen::Quaterniond rotation =
      (truth.rotation * Eigen::Quaterniond(Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitX())))
          .normalized();
  const Eigen::Vector3d centre = truth.translation + Eigen::Vector3d(0.03, 0, 0);
  auto rviz = StartPeer(
      "rviz.log",
      {std::to_string(kDomain), "initialpose", "map", "10", std::to_string(centre.x()),
       std::to_string(centre.y()), std::to_string(centre.z()), std::to_string(rotation.x()),
       std::to_string(rotation.y()), std::to_string(rotation.z()), std::to_string(rotation.w())});
  ASSERT_EQ(rviz->Wait(20s).value_or(-1), 0) << rviz->Log();
  const std::size_t sent_at = received_.pose_count();
  ASSERT_TRUE(WaitFor(
      [&] {
        std::lock_guard lock(received_.mutex);
        return std::count_if(received_.poses.begin() + static_cast<std::ptrdiff_t>(sent_at),
                             received_.poses.end(), [](const dds::ReceivedPose& p) {
                               return p.pose.state == dds::TrackingState::kTracking;
                             }) >= 10;
      },
      30s))
      << "no tracking after the initial pose\n"
      << daemon->Log();
  daemon->Signal(SIGTERM);
  EXPECT_EQ(daemon->Wait(10s).value_or(-1), 0) << daemon->Log();
  EXPECT_NE(daemon->Log().find("initial pose received"), std::string::npos) << daemon->Log();
  std::lock_guard lock(received_.mutex);
  int tracked = 0;
  for (std::size_t i = sent_at; i < received_.poses.size(); ++i) {
    const dds::ReceivedPose& p = received_.poses[i];
    if (p.pose.state != dds::TrackingState::kTracking) continue;
    ++tracked;
    EXPECT_LT((p.pose.world_from_cam.translation - truth.translation).norm(), 0.005)
        << "frame " << p.pose.frame << ": on the wrong copy, or off";
    EXPECT_LT(p.pose.world_from_cam.rotation.angularDistance(truth.rotation), 0.005);
  }
  EXPECT_GE(tracked, 10);
}

}  // namespace
// Bad initial poses from a Cyclone peer (another frame, 1 km outside the map) are refused and
// counted in sextantd's diagnostics, and a good one after them is accepted and applied.
TEST_F(RosDaemonTest, RefusedInitialPosesAreCountedInTheDiagnostics) {
  constexpr int kDomain = 213;
  const std::string domain = std::to_string(kDomain);
  auto diagnostics = StartPeer("diagnostics.log", {domain, "diagnostics", "100000", "120"});
  Subscribe(kDomain, "inputs");
  auto daemon = Start(WriteConfig(kDomain, "inputs", true));
  ASSERT_TRUE(WaitFor([&] { return received_.pose_count() >= 5; }, 60s)) << daemon->Log();
  const Rigid3 truth = ReadWorldFromCam(scene_ / "desk/video/groundtruth.txt").front();
  const auto send = [&](const std::string& name, const std::string& frame, double x) {
    auto rviz = StartPeer(name, {domain, "initialpose", frame, "10", std::to_string(x),
                                 std::to_string(truth.translation.y()),
                                 std::to_string(truth.translation.z()), "0", "0", "0", "1"});
    ASSERT_EQ(rviz->Wait(20s).value_or(-1), 0) << rviz->Log();
  };
  send("odom.log", "odom", truth.translation.x());
  send("far.log", "map", 1000.0);
  ASSERT_TRUE(WaitFor(
      [&] {
        const std::string log = diagnostics->Log();
        return log.find("initial_pose_wrong_frame=1") != std::string::npos &&
               log.find("initial_pose_outside_map=1") != std::string::npos;
      },
      20s))
      << diagnostics->Log();
  EXPECT_EQ(daemon->Log().find("initial pose received"), std::string::npos) << daemon->Log();
  send("good.log", "map", truth.translation.x());
  EXPECT_TRUE(WaitFor(
      [&] { return diagnostics->Log().find("initial_pose_accepted=1") != std::string::npos; }, 20s))
      << diagnostics->Log();
  diagnostics->Signal(SIGKILL);
  daemon->Signal(SIGTERM);
  EXPECT_EQ(daemon->Wait(10s).value_or(-1), 0) << daemon->Log();
  EXPECT_NE(daemon->Log().find("initial pose received"), std::string::npos) << daemon->Log();
  EXPECT_NE(daemon->Log().find("refused 1 input sample(s)"), std::string::npos) << daemon->Log();
}

}  // namespace sextant
