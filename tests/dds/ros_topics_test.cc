// The ROS 2 conventions of Sextant's publisher, checked from another DDS implementation: a
// Cyclone DDS process (tests/dds/cyclone_ros_peer.c) plays the tf2 listener, the diagnostics
// monitor, RViz's map display and initial pose, and the robot's odometry. Domains 114..118.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <mutex>
#include <sstream>
#include <thread>

#include "dds_test_util.h"
#include "sextant/core/clock.h"
#include "sextant/core/error.h"
#include "sextant/dds/participant.h"
#include "sextant/dds/publisher.h"
#include "sextant/dds/subscriber.h"
#include "sextant/dds/topics.h"
#include "sextant/testing/pose_matchers.h"

namespace sextant::dds {
namespace {

using namespace std::chrono_literals;
using sextant::testing::IsNearPose;

std::string CycloneUri() {
  return "CYCLONEDDS_URI=file://" + testing::ConfigFile("cyclone-loopback.xml").string();
}

// A Cyclone peer in `mode`, started and ready.
std::unique_ptr<testing::Child> StartPeer(int domain, std::vector<std::string> args) {
  std::vector<std::string> argv = {CYCLONE_ROS_PEER, std::to_string(domain)};
  argv.insert(argv.end(), args.begin(), args.end());
  auto peer = std::make_unique<testing::Child>(argv, std::vector<std::string>{CycloneUri()});
  std::string line;
  EXPECT_TRUE(peer->ReadLine(&line, 5s))
      << "the Cyclone peer did not start: " << peer->ReadAllStderr();
  EXPECT_EQ(line, "ready");
  return peer;
}

struct TransformLine {
  std::string parent, child;
  std::int64_t stamp_ns = 0;
  Rigid3 transform;  // parent_from_child
};

bool ParseTransform(const std::string& text, TransformLine* t) {
  std::istringstream in(text);
  std::int64_t sec = 0, nanosec = 0;
  double p[3], q[4];
  in >> t->parent >> t->child >> sec >> nanosec >> p[0] >> p[1] >> p[2] >> q[0] >> q[1] >> q[2] >>
      q[3];
  t->stamp_ns = sec * 1'000'000'000 + nanosec;
  t->transform.translation = {p[0], p[1], p[2]};
  t->transform.rotation = Eigen::Quaterniond(q[3], q[0], q[1], q[2]);
  return !in.fail();
}

PublisherOptions Options(int domain) {
  PublisherOptions o;
  o.domain = domain;
  o.camera = "ros";
  o.frame_id = "fountain";
  o.profiles = testing::LoopbackProfile();
  return o;
}

// Where the camera sits on the robot: 10 cm forward, 50 cm up, looking along the base's x axis
// (optical z forward = base x, optical x = base -y, optical y = base -z).
Rigid3 CameraOnBase() {
  Eigen::Matrix3d r;
  r << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  return {Eigen::Quaterniond(r), {0.1, 0, 0.5}};
}

// Publishes poses stamped now until `done`, keeping what was sent.
std::vector<PoseSample> PublishUntil(Publisher* publisher, const std::atomic<bool>& done) {
  std::vector<PoseSample> sent;
  const auto end = std::chrono::steady_clock::now() + 8s;
  for (std::uint64_t frame = 1; !done && std::chrono::steady_clock::now() < end; ++frame) {
    PoseSample pose = testing::MakePose(frame);
    pose.stamp_ns = RealtimeNs();
    pose.state = TrackingState::kTracking;
    sent.push_back(pose);
    EXPECT_TRUE(publisher->PublishPose(pose));
    std::this_thread::sleep_for(10ms);
  }
  return sent;
}

// Reads transform lines from `peer` in another thread until `count` with `parent` came.
class TransformCollector {
 public:
  TransformCollector(testing::Child* peer, std::string parent, std::size_t count)
      : thread_([this, peer, parent, count] {
          std::string text;
          while (got_.size() < count && peer->ReadLine(&text, 5s)) {
            TransformLine t;
            if (ParseTransform(text, &t) && t.parent == parent) got_.push_back(t);
          }
          done_ = true;
        }) {}
  ~TransformCollector() {
    if (thread_.joinable()) thread_.join();
  }
  const std::atomic<bool>& done() const { return done_; }
  const std::vector<TransformLine>& Join() {
    thread_.join();
    return got_;
  }

 private:
  std::vector<TransformLine> got_;
  std::atomic<bool> done_{false};
  std::thread thread_;
};

const PoseSample* SentWithStamp(const std::vector<PoseSample>& sent, std::int64_t stamp_ns) {
  for (const PoseSample& s : sent) {
    if (s.stamp_ns == stamp_ns) return &s;
  }
  return nullptr;
}

TEST(RosTopicsTest, TfCarriesMapToCameraEqualToThePose) {
  constexpr int kDomain = 114;
  auto listener = StartPeer(kDomain, {"tf", "rt/tf", "10", "10"});
  const auto publisher = Publisher::Create(Options(kDomain));
  TransformCollector collector(listener.get(), "fountain", 10);
  const std::vector<PoseSample> sent = PublishUntil(publisher.get(), collector.done());
  const std::vector<TransformLine>& got = collector.Join();
  EXPECT_EQ(listener->Wait(5s), 0) << listener->ReadAllStderr();
  ASSERT_EQ(got.size(), 10u);
  for (const TransformLine& t : got) {
    EXPECT_EQ(t.child, "ros_optical_frame");
    const PoseSample* s = SentWithStamp(sent, t.stamp_ns);
    ASSERT_NE(s, nullptr) << "a transform with a stamp no pose had: " << t.stamp_ns;
    EXPECT_EQ(t.transform.translation, s->world_from_cam.translation);
    EXPECT_EQ(t.transform.rotation.coeffs(), s->world_from_cam.rotation.coeffs());
  }
}

// REP 105: with odometry, the localizer publishes map -> odom such that map -> odom -> base ->
// camera is the camera's pose; the base -> camera mounting goes on rt/tf_static.
TEST(RosTopicsTest, WithOdometryTfCarriesMapToOdom) {
  constexpr int kDomain = 115;
  const Rigid3 odom_from_base{Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ())),
                              {2.0, -1.0, 0.0}};
  const Eigen::Quaterniond& q = odom_from_base.rotation;
  auto odometry = StartPeer(kDomain, {"odom", "odom", "base_link", "100", "12", "2.0", "-1.0",
                                      "0.0", std::to_string(q.x()), std::to_string(q.y()),
                                      std::to_string(q.z()), std::to_string(q.w())});
  PublisherOptions options = Options(kDomain);
  options.tf.odom_frame = "odom";
  options.tf.base_frame = "base_link";
  options.tf.base_from_camera = CameraOnBase();
  const auto publisher = Publisher::Create(options);
  ASSERT_TRUE(testing::WaitFor([&] { return publisher->odometry_received() > 5; }, 5s))
      << "no odometry arrived from the Cyclone peer";

  // rt/tf carries the odometry too: the listener reads on until ten of ours came.
  auto listener = StartPeer(kDomain, {"tf", "rt/tf", "1000000", "10"});
  TransformCollector collector(listener.get(), "fountain", 10);
  const std::vector<PoseSample> sent = PublishUntil(publisher.get(), collector.done());
  const std::vector<TransformLine>& got = collector.Join();
  listener->Signal(SIGKILL);
  ASSERT_EQ(got.size(), 10u);
  // The odometry's stamps are its own; the printed decimals (std::to_string) are what it sent.
  const Rigid3 sent_odom{
      Eigen::Quaterniond(std::stod(std::to_string(q.w())), std::stod(std::to_string(q.x())),
                         std::stod(std::to_string(q.y())), std::stod(std::to_string(q.z()))),
      odom_from_base.translation};
  for (const TransformLine& t : got) {
    EXPECT_EQ(t.child, "odom");
    const PoseSample* s = SentWithStamp(sent, t.stamp_ns);
    ASSERT_NE(s, nullptr);
    const Rigid3 world_from_cam = t.transform * sent_odom * CameraOnBase();
    EXPECT_THAT(world_from_cam, IsNearPose(s->world_from_cam, 1e-6, 1e-6));
  }
  EXPECT_EQ(publisher->tf_skipped(), 0u);

  auto mounting = StartPeer(kDomain, {"tf", "rt/tf_static", "1", "10"});
  std::string text;
  ASSERT_TRUE(mounting->ReadLine(&text, 10s)) << mounting->ReadAllStderr();
  TransformLine t;
  ASSERT_TRUE(ParseTransform(text, &t)) << text;
  EXPECT_EQ(t.parent, "base_link");
  EXPECT_EQ(t.child, "ros_optical_frame");
  EXPECT_THAT(t.transform, IsNearPose(CameraOnBase(), 1e-12, 1e-12));
  odometry->Signal(SIGKILL);
}

// Without odometry, frames the odometry cannot cover are not guessed: a pose long after the
// last odometry publishes no map -> odom.
TEST(RosTopicsTest, StaleOdometryPublishesNoMapToOdom) {
  constexpr int kDomain = 116;
  auto odometry = StartPeer(
      kDomain, {"odom", "odom", "base_link", "50", "3", "0", "0", "0", "0", "0", "0", "1"});
  PublisherOptions options = Options(kDomain);
  options.tf.odom_frame = "odom";
  options.tf.base_frame = "base_link";
  const auto publisher = Publisher::Create(options);
  // 3 s of odometry: discovery under a sanitizer can take longer than a short burst lasts.
  ASSERT_TRUE(testing::WaitFor([&] { return publisher->odometry_received() > 0; }, 5s));
  EXPECT_EQ(odometry->Wait(10s), 0);
  PoseSample pose = testing::MakePose(1);
  pose.state = TrackingState::kTracking;
  pose.stamp_ns = RealtimeNs() + 1'000'000'000;  // 1 s after the last odometry
  EXPECT_TRUE(publisher->PublishPose(pose));
  EXPECT_EQ(publisher->tf_skipped(), 1u);
}

TEST(RosTopicsTest, DiagnosticsAndMapPointsReachRosTools) {
  constexpr int kDomain = 117;
  const auto publisher = Publisher::Create(Options(kDomain));
  // Published before any reader exists: the map display still gets it (transient local).
  const std::vector<Eigen::Vector3d> points = {{1.5, -2.25, 3.0}, {0, 0, 0}, {-4.0, 5.5, 0.125}};
  ASSERT_TRUE(publisher->PublishMapPoints(points));
  auto cloud = StartPeer(kDomain, {"cloud", MapPointsTopic("ros"), "10"});
  std::string text;
  ASSERT_TRUE(cloud->ReadLine(&text, 10s)) << cloud->ReadAllStderr();
  EXPECT_EQ(text, "fountain 3 1 12 x:0:7,y:4:7,z:8:7 1.5 -2.25 3 -4 5.5 0.125");

  // Sextant's own subscriber (behind `sextant view`) finds the camera and decodes the points.
  std::mutex mutex;
  std::vector<float> decoded;
  std::string camera, frame;
  SubscriberOptions subscriber_options;
  subscriber_options.domain = kDomain;
  subscriber_options.profiles = testing::LoopbackProfile();
  SubscriberCallbacks callbacks;
  callbacks.pose = [](const ReceivedPose&) {};
  callbacks.map_points = [&](const std::string& c, const std::string& f,
                             const std::vector<float>& xyz) {
    std::lock_guard lock(mutex);
    camera = c;
    frame = f;
    decoded = xyz;
  };
  const auto subscriber = Subscriber::Create(subscriber_options, std::move(callbacks));
  ASSERT_TRUE(testing::WaitFor(
      [&] {
        std::lock_guard lock(mutex);
        return !decoded.empty();
      },
      10s));
  {
    std::lock_guard lock(mutex);
    EXPECT_EQ(camera, "ros");
    EXPECT_EQ(frame, "fountain");
    EXPECT_EQ(decoded, (std::vector<float>{1.5f, -2.25f, 3, 0, 0, 0, -4, 5.5f, 0.125f}));
  }

  auto monitor = StartPeer(kDomain, {"diagnostics", "1", "10"});
  DiagnosticsSample d;
  d.level = DiagnosticLevel::kWarn;
  d.name = "sextant: ros";
  d.message = "tracking with few inliers";
  d.hardware_id = "/dev/video0";
  d.values = {{"state", "weak"}, {"inliers", "17"}};
  std::string line;
  bool received = false;
  const auto end = std::chrono::steady_clock::now() + 8s;
  while (!received && std::chrono::steady_clock::now() < end) {
    ASSERT_TRUE(publisher->PublishDiagnostics(d));
    received = monitor->ReadLine(&line, 200ms);
  }
  ASSERT_TRUE(received) << monitor->ReadAllStderr();
  EXPECT_EQ(line, "1 sextant: ros|tracking with few inliers|/dev/video0|state=weak;inliers=17;");
}

// Like AMCL's amcl_pose: a subscriber that comes late still gets the last pose.
// A rig on one participant: its body publishes map -> base_link on rt/tf (the pose of the
// body), each camera only its mounting base_link -> camera on rt/tf_static, never a transform
// of its own on rt/tf (a frame has one parent).
TEST(RosTopicsTest, ARigsBodyPublishesMapToBaseAndItsCamerasTheirMountings) {
  constexpr int kDomain = 119;
  auto listener = StartPeer(kDomain, {"tf", "rt/tf", "40", "10"});
  ParticipantOptions participant;
  participant.domain = kDomain;
  participant.profiles = testing::LoopbackProfile();
  const std::shared_ptr<Participant> shared = Participant::Create(participant);
  PublisherOptions body = Options(kDomain);
  body.camera = "rig";
  body.tf.role = TfOptions::Role::kRigBody;
  body.tf.base_frame = "base_link";
  PublisherOptions camera = Options(kDomain);
  camera.camera = "front";
  camera.tf.role = TfOptions::Role::kRigCamera;
  camera.tf.base_frame = "base_link";
  camera.tf.base_from_camera = CameraOnBase();
  camera.read_initial_pose = false;
  const auto body_publisher = Publisher::Create(body, shared);
  const auto camera_publisher = Publisher::Create(camera, shared);
  std::vector<TransformLine> got;  // the reader's until it is joined
  std::atomic<std::size_t> count{0};
  std::vector<PoseSample> sent;
  std::thread reader([&] {
    std::string text;
    while (got.size() < 40 && listener->ReadLine(&text, 5s)) {
      TransformLine t;
      if (ParseTransform(text, &t)) got.push_back(t);
      count.store(got.size(), std::memory_order_release);
    }
  });
  for (std::uint64_t frame = 1; frame <= 200 && count.load(std::memory_order_acquire) < 40;
       ++frame) {
    PoseSample pose = testing::MakePose(frame);
    pose.stamp_ns = RealtimeNs();
    pose.state = TrackingState::kTracking;
    sent.push_back(pose);
    EXPECT_TRUE(body_publisher->PublishPose(pose));
    PoseSample from_body = pose;
    from_body.world_from_cam = pose.world_from_cam * CameraOnBase();
    EXPECT_TRUE(camera_publisher->PublishPose(from_body));
    std::this_thread::sleep_for(10ms);
  }
  reader.join();
  listener->Signal(SIGKILL);
  ASSERT_EQ(got.size(), 40u) << "transforms on rt/tf";
  for (const TransformLine& t : got) {
    EXPECT_EQ(t.parent, "fountain");
    EXPECT_EQ(t.child, "base_link") << "only the body's pose goes on rt/tf";
    const PoseSample* s = SentWithStamp(sent, t.stamp_ns);
    ASSERT_NE(s, nullptr);
    EXPECT_THAT(t.transform, IsNearPose(s->world_from_cam, 1e-12, 1e-12));
  }
  auto mounting = StartPeer(kDomain, {"tf", "rt/tf_static", "1", "10"});
  std::string text;
  ASSERT_TRUE(mounting->ReadLine(&text, 10s)) << mounting->ReadAllStderr();
  TransformLine t;
  ASSERT_TRUE(ParseTransform(text, &t)) << text;
  EXPECT_EQ(t.parent, "base_link");
  EXPECT_EQ(t.child, "front_optical_frame");
  EXPECT_THAT(t.transform, IsNearPose(CameraOnBase(), 1e-12, 1e-12));
  // The body has no mounting of its own, and both refuse what a rig is not.
  PublisherOptions no_base = body;
  no_base.tf.base_frame.clear();
  EXPECT_THROW(no_base.Check(), InputError);
  PublisherOptions mounted_body = body;
  mounted_body.tf.base_from_camera = CameraOnBase();
  EXPECT_THROW(mounted_body.Check(), InputError);
}

TEST(RosTopicsTest, PoseCovIsLatchedForALateSubscriber) {
  constexpr int kDomain = 114;
  const auto publisher = Publisher::Create(Options(kDomain));
  PoseSample last;
  for (std::uint64_t frame = 1; frame <= 3; ++frame) {
    last = testing::MakePose(frame);
    last.state = TrackingState::kTracking;
    ASSERT_TRUE(publisher->PublishPose(last));
  }
  auto late = StartPeer(kDomain, {"latched-pose", TopicName(TopicKind::kPoseCov, "ros"), "10"});
  std::string text;
  ASSERT_TRUE(late->ReadLine(&text, 10s)) << late->ReadAllStderr();
  std::istringstream in(text);
  std::int64_t sec = 0, nanosec = 0;
  Eigen::Vector3d p;
  ASSERT_TRUE(in >> sec >> nanosec >> p.x() >> p.y() >> p.z()) << text;
  EXPECT_EQ(sec * 1'000'000'000 + nanosec, last.stamp_ns);
  EXPECT_EQ(p, last.world_from_cam.translation);
}

TEST(RosTopicsTest, InitialPoseIsTheCameraPoseFromTheBasePose) {
  constexpr int kDomain = 118;
  PublisherOptions options = Options(kDomain);
  options.tf.base_frame = "base_link";
  options.tf.base_from_camera = CameraOnBase();
  const auto publisher = Publisher::Create(options);
  InitialPose pose;
  EXPECT_FALSE(publisher->TakeInitialPose(&pose));

  // RViz's "2D Pose Estimate": a base pose on the floor, yaw only.
  auto rviz = StartPeer(kDomain, {"initialpose", "fountain", "10", "3", "4", "0", "0", "0",
                                  "0.70710678118654757", "0.70710678118654757"});
  EXPECT_EQ(rviz->Wait(10s), 0) << rviz->ReadAllStderr();
  ASSERT_TRUE(testing::WaitFor([&] { return publisher->TakeInitialPose(&pose); }, 5s));
  const Rigid3 world_from_base{Eigen::Quaterniond(0.70710678118654757, 0, 0, 0.70710678118654757),
                               {3, 4, 0}};
  EXPECT_THAT(pose.world_from_cam, IsNearPose(world_from_base * CameraOnBase(), 1e-12, 1e-12));
  EXPECT_DOUBLE_EQ(pose.covariance(0, 0), 0.25);
  EXPECT_FALSE(publisher->TakeInitialPose(&pose)) << "one pose is taken once";

  // A pose in another frame is not ours to use.
  auto wrong = StartPeer(kDomain, {"initialpose", "odom", "10", "0", "0", "0", "0", "0", "0", "1"});
  EXPECT_EQ(wrong->Wait(10s), 0) << wrong->ReadAllStderr();
  std::this_thread::sleep_for(300ms);
  EXPECT_FALSE(publisher->TakeInitialPose(&pose));
}

}  // namespace
}  // namespace sextant::dds
