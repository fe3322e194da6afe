// sextantd end to end, as systemd would run it: a real process replaying the built-in scene's
// video, real DDS subscribers on loopback, signals for reload and stop.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <mutex>

#include "process.h"
#include "sextant/dds/subscriber.h"
#include "sextant/testing/data.h"

namespace sextant {
namespace {

using namespace std::chrono_literals;

std::filesystem::path EnvPath(const char* name) {
  const char* value = std::getenv(name);
  return value ? std::filesystem::path(value) : std::filesystem::path();
}

struct Truth {
  Eigen::Vector3d centre;
  Eigen::Quaterniond rotation;  // world_from_cam
};

std::vector<Truth> ReadGroundTruth(const std::filesystem::path& file) {
  std::vector<Truth> truth;
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    double t, x, y, z, qx, qy, qz, qw;
    s >> t >> x >> y >> z >> qx >> qy >> qz >> qw;
    truth.push_back({{x, y, z}, Eigen::Quaterniond(qw, qx, qy, qz)});
  }
  return truth;
}

// Collects what the subscribers receive.
struct Received {
  std::mutex mutex;
  std::vector<dds::ReceivedPose> poses;
  std::vector<dds::StatusSample> statuses;
  std::size_t pose_count() {
    std::lock_guard lock(mutex);
    return poses.size();
  }
  bool HasStatus(const std::string& state, const std::string& message_part = "") {
    std::lock_guard lock(mutex);
    return std::any_of(statuses.begin(), statuses.end(), [&](const dds::StatusSample& s) {
      return s.state == state && s.message.find(message_part) != std::string::npos;
    });
  }
};

class DaemonTest : public ::testing::Test {
 protected:
  void SetUp() override {
    scene_ = EnvPath("SEXTANT_TEST_SCENE");
    ASSERT_TRUE(std::filesystem::exists(scene_ / "desk.smap"))
        << "SEXTANT_TEST_SCENE must name the folder made by tests/daemon/make_scene.sh (ctest "
           "runs it as the fixture daemon/scene)";
    binary_ = EnvPath("SEXTANT_BINARY_DIR") / "daemon/sextantd";
    source_ = EnvPath("SEXTANT_SOURCE_DIR");
    ASSERT_TRUE(std::filesystem::exists(binary_)) << binary_;
    map_ = scratch_.path() / "map.smap";
    std::filesystem::copy_file(scene_ / "desk.smap", map_);
  }

  // A config replaying the scene's video; `extra` is appended (YAML).
  std::filesystem::path WriteConfig(int domain, const std::string& camera, bool loop,
                                    const std::string& extra = "") {
    const std::filesystem::path path = scratch_.path() / "sextant.yaml";
    std::ofstream out(path);
    out << "camera_name: " << camera << "\nmap: " << map_.string() << "\n"
        << "source:\n  type: replay\n  replay:\n    path: " << (scene_ / "desk/video/rgb.txt")
        << "\n    pacing: fixed\n    fps: 30\n    loop: " << (loop ? "true" : "false") << "\n"
        << "pipeline:\n  drop_policy: lossless\n"
        << "dds:\n  domain: " << domain
        << "\n  profiles: " << (source_ / "config/dds/sextant-loopback.xml")
        << "\n  wait_for_readers: 1\n"
        << "status:\n  period_ms: 200\n"
        << extra;
    return path;
  }

  void Subscribe(int domain, const std::string& camera) {
    dds::SubscriberOptions rich;
    rich.domain = domain;
    rich.camera = camera;
    rich.profiles = source_ / "config/dds/sextant-loopback.xml";
    rich.reliable = true;
    rich_ = dds::Subscriber::Create(
        rich,
        [this](const dds::ReceivedPose& p) {
          std::lock_guard lock(received_.mutex);
          received_.poses.push_back(p);
        },
        [this](const std::string&, const dds::StatusSample& s) {
          std::lock_guard lock(received_.mutex);
          received_.statuses.push_back(s);
        });
  }

  bool WaitFor(const std::function<bool()>& condition, std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (!condition()) {
      if (std::chrono::steady_clock::now() > deadline) return false;
      std::this_thread::sleep_for(5ms);
    }
    return true;
  }

  std::unique_ptr<testing::Process> Start(const std::filesystem::path& config) {
    auto process = std::make_unique<testing::Process>(
        std::vector<std::string>{binary_.string(), "--config", config.string()},
        scratch_.path() / "sextantd.log");
    EXPECT_TRUE(process->started());
    return process;
  }

  testing::ScratchDir scratch_;
  std::filesystem::path scene_, binary_, source_, map_;
  Received received_;
  std::unique_ptr<dds::Subscriber> rich_;
};

TEST_F(DaemonTest, ReplaysTheVideoOnePosePerFrameInOrderAndAccurate) {
  Subscribe(141, "e2e");
  auto daemon = Start(WriteConfig(141, "e2e", false));
  const std::optional<int> code = daemon->Wait(60s);
  ASSERT_TRUE(code.has_value()) << "sextantd did not finish the replay\n" << daemon->Log();
  EXPECT_EQ(*code, 0) << daemon->Log();
  WaitFor([&] { return received_.pose_count() >= 60; }, 2s);
  const std::vector<Truth> truth = ReadGroundTruth(scene_ / "desk/video/groundtruth.txt");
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
    position_errors.push_back((p.pose.world_from_cam.translation - truth[i].centre).norm());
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

TEST_F(DaemonTest, SigtermStopsCleanlyWithinASecond) {
  Subscribe(142, "stopper");
  auto daemon = Start(WriteConfig(142, "stopper", true));
  ASSERT_TRUE(WaitFor([&] { return received_.pose_count() >= 10; }, 30s)) << daemon->Log();
  const auto start = std::chrono::steady_clock::now();
  daemon->Signal(SIGTERM);
  const std::optional<int> code = daemon->Wait(3s);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_TRUE(code.has_value()) << daemon->Log();
  EXPECT_EQ(*code, 0) << daemon->Log();
  EXPECT_LT(seconds, 1.0);
  EXPECT_TRUE(WaitFor([&] { return received_.HasStatus("stopping"); }, 2s)) << "no final status";
  for (const auto& entry : std::filesystem::directory_iterator("/dev/shm")) {
    EXPECT_EQ(entry.path().filename().string().rfind("fastrtps_", 0), std::string::npos)
        << "left in /dev/shm: " << entry.path();
  }
}

// SIGHUP mid-stream: a good map is swapped in, a corrupt and a truncated one are refused, and
// no frame is lost either way.
TEST_F(DaemonTest, SighupReloadsTheMapWithoutLosingFrames) {
  Subscribe(143, "reloader");
  auto daemon = Start(WriteConfig(143, "reloader", false));
  ASSERT_TRUE(WaitFor([&] { return received_.pose_count() >= 10; }, 30s)) << daemon->Log();
  daemon->Signal(SIGHUP);  // the same map again: accepted
  ASSERT_TRUE(WaitFor([&] { return received_.HasStatus("tracking", "map reloaded"); }, 5s))
      << daemon->Log();
  const std::string good = [&] {
    std::ifstream in(map_, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }();
  std::ofstream(map_, std::ios::binary | std::ios::trunc) << good.substr(0, good.size() / 2);
  daemon->Signal(SIGHUP);
  ASSERT_TRUE(WaitFor([&] { return received_.HasStatus("tracking", "refused"); }, 5s))
      << daemon->Log();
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
