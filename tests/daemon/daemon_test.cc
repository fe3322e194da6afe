// sextantd end to end, as systemd would run it: a real process replaying the built-in scene's
// video, real DDS subscribers on loopback, signals for reload and stop.
#include <map>
#include <set>

#include "daemon_fixture.h"
#include "sextant/map/map_file.h"
#include "sextant/testing/data.h"
#include "sextant/testing/time_scale.h"

namespace sextant {
namespace {

using namespace std::chrono_literals;

TEST_F(DaemonTest, ReplaysTheVideoOnePosePerFrameInOrderAndAccurate) {
  Subscribe(141, "e2e");
  auto daemon = Start(WriteConfig(141, "e2e", false));
  // 60 s for 60 frames at 30 fps: a replay that takes longer lags far behind its camera.
  const std::optional<int> code = daemon->Wait(testing::Scaled(60s));
  ASSERT_TRUE(code.has_value()) << "sextantd did not finish the replay\n" << daemon->Log();
  EXPECT_EQ(*code, 0) << daemon->Log();
  WaitFor([&] { return received_.pose_count() >= 60; }, testing::Scaled(2s));
  const std::vector<Rigid3> truth = ReadWorldFromCam(scene_ / "desk/video/groundtruth.txt");
  ASSERT_EQ(truth.size(), 60u);
  std::lock_guard lock(received_.mutex);
  ASSERT_EQ(received_.poses.size(), truth.size()) << daemon->Log();
  std::vector<double> position_errors, rotation_errors;
  int tracked = 0;
  for (std::size_t i = 0; i < received_.poses.size(); ++i) {
    const dds::ReceivedPose& p = received_.poses[i];
    ASSERT_EQ(p.pose.frame, i) << "out of order";
    EXPECT_EQ(p.camera, "e2e");
    EXPECT_TRUE(p.rich);
    if (p.pose.state == dds::TrackingState::kLost) continue;
    ++tracked;
    position_errors.push_back((p.pose.world_from_cam.translation - truth[i].translation).norm());
    rotation_errors.push_back(p.pose.world_from_cam.rotation.angularDistance(truth[i].rotation) *
                              180 / M_PI);
    EXPECT_GT(p.pose.latency.total_ms, 0);
    EXPECT_GT(p.pose.covariance(0, 0), 0);
  }
  EXPECT_GE(tracked, 57) << "tracked frames out of 60";
  std::sort(position_errors.begin(), position_errors.end());
  std::sort(rotation_errors.begin(), rotation_errors.end());
  ASSERT_FALSE(position_errors.empty());
  const double median_position = position_errors[position_errors.size() / 2];
  const double median_rotation = rotation_errors[rotation_errors.size() / 2];
  RecordProperty("median_position_mm", std::to_string(median_position * 1000));
  RecordProperty("median_rotation_deg", std::to_string(median_rotation));
  EXPECT_LT(median_position, 0.005) << "metres";
  EXPECT_LT(median_rotation, 0.2) << "degrees";
}

// A ROS 2 user on Cyclone DDS (rmw_cyclonedds): a subscriber built on Cyclone 0.10 receives
// rt/<camera>/pose from sextantd over loopback UDP, with the poses of the scene's video. The
// reader is `reliability` (reliable or best_effort); `dds_extra` goes into the dds section.
class CycloneDaemonTest : public DaemonTest {
 protected:
  void ExpectCycloneReceivesPoses(int domain, const std::string& reliability,
                                  const std::string& dds_extra) {
    constexpr int kCount = 20;
    setenv("CYCLONEDDS_URI",
           ("file://" + (source_ / "config/dds/cyclone-loopback.xml").string()).c_str(), 1);
    testing::Process listener({CYCLONE_ROS_PEER, std::to_string(domain), "pose", "rt/cyclone/pose",
                               std::to_string(kCount), "60", reliability},
                              scratch_.path() / "cyclone.log");
    unsetenv("CYCLONEDDS_URI");
    ASSERT_TRUE(WaitFor([&] { return listener.Log().find("ready") != std::string::npos; }, 10s))
        << listener.Log();
    auto daemon = Start(WriteConfig(domain, "cyclone", false, "", "", "", dds_extra));
    const std::optional<int> listened = listener.Wait(60s);
    ASSERT_TRUE(listened.has_value()) << listener.Log();
    EXPECT_EQ(*listened, 0) << listener.Log() << daemon->Log();
    daemon->Signal(SIGTERM);
    EXPECT_TRUE(daemon->Wait(5s).has_value());
    const std::vector<Rigid3> truth = ReadWorldFromCam(scene_ / "desk/video/groundtruth.txt");
    std::istringstream lines(listener.Log());
    std::string line;
    int poses = 0, close = 0;
    while (std::getline(lines, line)) {
      std::istringstream in(line);
      std::string frame_id;
      long sec = 0, nanosec = 0;
      Eigen::Vector3d p;
      if (!(in >> frame_id >> sec >> nanosec >> p.x() >> p.y() >> p.z())) continue;
      ++poses;
      EXPECT_EQ(frame_id, "map");
      EXPECT_GT(sec, 1'600'000'000) << "header.stamp is the capture time (realtime clock)";
      // Poses of tracked frames only: each is within 1 cm of one of the video's true centres.
      const bool near = std::any_of(truth.begin(), truth.end(), [&](const Rigid3& t) {
        return (t.translation - p).norm() < 0.01;
      });
      close += near;
    }
    EXPECT_EQ(poses, kCount);
    EXPECT_GE(close, kCount - 1);
  }
};

TEST_F(CycloneDaemonTest, CycloneSubscriberReceivesThePoseTopic) {
  ExpectCycloneReceivesPoses(146, "reliable", "");
}

// dds.pose_reliability: best_effort (no allocation when publishing) still reaches a best-effort
// ROS 2 reader, here Cyclone's, as SensorDataQoS subscribers are.
TEST_F(CycloneDaemonTest, BestEffortPosesReachABestEffortCycloneReader) {
  ExpectCycloneReceivesPoses(149, "best_effort", "  pose_reliability: best_effort\n");
}

TEST_F(DaemonTest, SigtermStopsCleanlyWithinASecond) {
  Subscribe(142, "stopper");
  auto daemon = Start(WriteConfig(142, "stopper", true));
  ASSERT_TRUE(WaitFor([&] { return received_.pose_count() >= 10; }, 30s)) << daemon->Log();
  // Only this process's files: other DDS programs (a ROS 2 node) may have theirs in /dev/shm.
  const std::vector<std::string> shm = testing::DevShmFilesOfProcess(daemon->pid());
  const auto start = std::chrono::steady_clock::now();
  daemon->Signal(SIGTERM);
  const std::optional<int> code = daemon->Wait(3s);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_TRUE(code.has_value()) << daemon->Log();
  EXPECT_EQ(*code, 0) << daemon->Log();
#ifdef SEXTANT_SANITIZED
  // Sanitized Debug builds run the teardown several times slower; the 1 s bound is the release
  // suite's.
  EXPECT_LT(seconds, 5.0);
#else
  EXPECT_LT(seconds, 1.0);
#endif
  EXPECT_TRUE(WaitFor([&] { return received_.HasStatus("stopping"); }, 2s)) << "no final status";
  for (const std::string& file : shm) {
    EXPECT_FALSE(std::filesystem::exists(file)) << "left in /dev/shm: " << file;
  }
}

// The desk's map with its extractor's settings edited: another first octave or contrast.
void RewriteSetting(const std::filesystem::path& path, const std::string& from,
                    const std::string& to) {
  KeypointMap map = ReadMap(path);
  const std::size_t at = map.extractor.settings.find(from);
  ASSERT_NE(at, std::string::npos) << map.extractor.settings;
  map.extractor.settings.replace(at, from.size(), to);
  WriteMap(map, path);
}

// SIGHUP mid-stream: a map that compares with what the daemon extracts is swapped in (one built
// at full resolution in place of the default's doubled image: the tracker queries both at
// octave 0); one of another contrast, a corrupt and a truncated one are refused, and no frame is
// lost either way.
TEST_F(DaemonTest, SighupReloadsTheMapWithoutLosingFrames) {
  Subscribe(143, "reloader");
  const std::string good = testing::ReadFile(map_);
  auto daemon = Start(WriteConfig(143, "reloader", false));
  ASSERT_TRUE(WaitFor([&] { return received_.pose_count() >= 10; }, 30s)) << daemon->Log();
  RewriteSetting(map_, "first_octave=-1;", "first_octave=0;");
  daemon->Signal(SIGHUP);
  ASSERT_TRUE(WaitFor([&] { return received_.HasStatus("ok", "map reloaded"); }, 5s))
      << daemon->Log();
  RewriteSetting(map_, "contrast=0.02;", "contrast=0.03;");
  daemon->Signal(SIGHUP);
  ASSERT_TRUE(WaitFor([&] { return received_.HasStatus("ok", "restart it"); }, 5s))
      << daemon->Log();
  std::ofstream(map_, std::ios::binary | std::ios::trunc) << good.substr(0, good.size() / 2);
  daemon->Signal(SIGHUP);
  ASSERT_TRUE(WaitFor([&] { return received_.HasStatus("ok", "truncated"); }, 5s)) << daemon->Log();
  std::ofstream(map_, std::ios::binary | std::ios::trunc) << "not a map at all";
  daemon->Signal(SIGHUP);
  const std::optional<int> code = daemon->Wait(60s);
  ASSERT_TRUE(code.has_value()) << daemon->Log();
  EXPECT_EQ(*code, 0) << daemon->Log();
  WaitFor([&] { return received_.pose_count() >= 60; }, 2s);
  std::lock_guard lock(received_.mutex);
  ASSERT_EQ(received_.poses.size(), 60u) << daemon->Log();
  int tracked = 0;
  for (std::size_t i = 0; i < received_.poses.size(); ++i) {
    EXPECT_EQ(received_.poses[i].pose.frame, i);
    tracked += received_.poses[i].pose.state != dds::TrackingState::kLost;
  }
  EXPECT_GE(tracked, 57);
  const std::string log = daemon->Log();
  EXPECT_NE(log.find("map reload refused"), std::string::npos) << log;
}

// Two cameras on one DDS domain: each camera's readers get that camera's poses only, on the
// rich topic and on the ROS one, and `sextant echo --camera all` sees both.
TEST_F(DaemonTest, TwoCamerasOnOneDomainKeepTheirPosesApart) {
  constexpr int kDomain = 147;
  auto config_for = [&](const std::string& camera) {
    const std::filesystem::path written = WriteConfig(kDomain, camera, true);
    const std::filesystem::path own = scratch_.path() / (camera + ".yaml");
    std::filesystem::rename(written, own);
    return own;
  };
  struct Reader {
    std::mutex mutex;
    std::vector<dds::ReceivedPose> poses;
    std::unique_ptr<dds::Subscriber> subscriber;
    std::size_t count() {
      std::lock_guard lock(mutex);
      return poses.size();
    }
  };
  std::map<std::string, Reader> readers;  // "<camera>" rich, "<camera>/ros" geometry_msgs
  for (const std::string camera : {"left", "right"}) {
    for (const bool ros : {false, true}) {
      Reader& reader = readers[ros ? camera + "/ros" : camera];
      dds::SubscriberOptions options;
      options.domain = kDomain;
      options.profiles = source_ / "config/dds/sextant-loopback.xml";
      options.reliable = true;
      if (ros) {
        options.topic = "rt/" + camera + "/pose";
      } else {
        options.camera = camera;
      }
      reader.subscriber = dds::Subscriber::Create(options, [&reader](const dds::ReceivedPose& p) {
        std::lock_guard lock(reader.mutex);
        reader.poses.push_back(p);
      });
    }
  }
  const std::filesystem::path left = config_for("left"), right = config_for("right");
  testing::Process echo({(testing::BinaryDir() / "tools/sextant").string(), "echo", "--domain",
                         std::to_string(kDomain), "--camera", "all", "--format", "jsonl", "--count",
                         "60", "--timeout", "60"},
                        scratch_.path() / "echo.jsonl");
  ASSERT_TRUE(echo.started());
  auto left_daemon = Start(left);
  auto right_daemon = std::make_unique<testing::Process>(
      std::vector<std::string>{binary_.string(), "--config", right.string()},
      scratch_.path() / "right.log");
  for (const char* name : {"left", "right", "left/ros", "right/ros"}) {
    ASSERT_TRUE(WaitFor([&] { return readers[name].count() >= 20; }, 60s))
        << name << "\n"
        << left_daemon->Log() << right_daemon->Log();
  }
  const std::optional<int> echo_code = echo.Wait(60s);
  ASSERT_TRUE(echo_code.has_value()) << echo.Log();
  EXPECT_EQ(*echo_code, 0) << echo.Log();
  for (auto* daemon : {left_daemon.get(), right_daemon.get()}) {
    daemon->Signal(SIGTERM);
    const std::optional<int> code = daemon->Wait(10s);
    ASSERT_TRUE(code.has_value()) << daemon->Log();
    EXPECT_EQ(*code, 0) << daemon->Log();
  }
  for (auto& [name, reader] : readers) {
    const std::string camera = name.substr(0, name.find('/'));
    std::lock_guard lock(reader.mutex);
    for (const dds::ReceivedPose& p : reader.poses) {
      ASSERT_EQ(p.camera, camera) << "a reader of " << name << " got a pose of " << p.camera;
    }
  }
  std::set<std::string> echoed;
  std::istringstream lines(echo.Log());
  for (std::string line; std::getline(lines, line);) {
    for (const char* camera : {"left", "right"}) {
      if (line.find(std::string("\"camera\":\"") + camera + "\"") != std::string::npos) {
        echoed.insert(camera);
      }
    }
  }
  EXPECT_EQ(echoed, (std::set<std::string>{"left", "right"})) << echo.Log();
}

TEST_F(DaemonTest, BadConfigExitsNonZeroNamingTheField) {
  const std::filesystem::path config =
      WriteConfig(144, "bad", false, "tracking:\n  max_prediction_gap: 1\n");
  auto daemon = Start(config);
  const std::optional<int> code = daemon->Wait(10s);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 1);
  EXPECT_NE(daemon->Log().find("tracking.max_prediction_gap: unknown key"), std::string::npos)
      << daemon->Log();
}

TEST_F(DaemonTest, MissingMapExitsNonZeroNamingTheFile) {
  std::filesystem::remove(map_);
  auto daemon = Start(WriteConfig(145, "nomap", false));
  const std::optional<int> code = daemon->Wait(10s);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 1);
  EXPECT_NE(daemon->Log().find(map_.string()), std::string::npos) << daemon->Log();
}

}  // namespace
}  // namespace sextant
