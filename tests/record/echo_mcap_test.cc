// `sextant echo --mcap` against a real publisher in this process (DDS domain 119): writes the
// recordings, the values published and the schema texts into <build>/tests/record/recordings,
// where the Node test (read_mcap.mjs) reads them back with @mcap/core and @foxglove's CDR
// reader. Each way echo stops is recorded once: --count, SIGINT, SIGTERM, --timeout.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "dds_test_util.h"
#include "sextant/dds/publisher.h"
#include "sextant/record/ros2_schemas.h"
#include "sextant/testing/build_paths.h"
#include "sextant/testing/disk_full.h"

namespace sextant::dds {
namespace {

using namespace std::chrono_literals;

constexpr int kDomain = 119;
constexpr const char* kCamera = "rec_cam";

std::string SextantBinary() { return (sextant::testing::BinaryDir() / "tools/sextant").string(); }
std::filesystem::path OutputDir() {
  const std::filesystem::path dir = sextant::testing::BinaryDir() / "tests/record/recordings";
  std::filesystem::create_directories(dir);
  return dir;
}

// Fresh output: a stale recording of an earlier run must not pass for this one's.
std::filesystem::path FreshOutput(const std::string& name) {
  const std::filesystem::path path = OutputDir() / name;
  std::filesystem::remove(path);
  std::filesystem::remove(path.string() + ".part");
  return path;
}

nlohmann::json PoseJson(const PoseSample& s) {
  const Rigid3& p = s.world_from_cam;
  std::vector<double> covariance;
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c) covariance.push_back(s.covariance(r, c));
  return {{"frame", s.frame},
          {"stamp_sec", s.stamp_ns / 1'000'000'000},
          {"stamp_nanosec", s.stamp_ns % 1'000'000'000},
          {"source_time_s", s.source_time_s},
          {"position", {p.translation.x(), p.translation.y(), p.translation.z()}},
          {"orientation_xyzw", {p.rotation.x(), p.rotation.y(), p.rotation.z(), p.rotation.w()}},
          {"covariance", covariance},
          {"inliers", s.inliers},
          {"matches", s.matches},
          {"keypoints", s.keypoints},
          {"rms_px", s.rms_px},
          {"state", static_cast<int>(s.state)},
          {"mode", s.mode},
          {"latency",
           {s.latency.queue_ms, s.latency.extract_ms, s.latency.match_ms, s.latency.pose_ms,
            s.latency.total_ms}}};
}

// Exact in float32, as PointCloud2 carries them.
std::vector<Eigen::Vector3d> MapPoints() { return {{1.5, -2.25, 3.0}, {0, 0.125, -8}, {4, 5, 6}}; }

// Publishes a pose every 10 ms while alive, and the status once; keeps what it sent, by frame.
class RecordingPublisher {
 public:
  RecordingPublisher() {
    PublisherOptions options;
    options.domain = kDomain;
    options.camera = kCamera;
    options.profiles = testing::LoopbackProfile();
    publisher_ = Publisher::Create(options);
    publisher_->PublishStatus(testing::MakeStatus());
    publisher_->PublishMapPoints(MapPoints());  // latched: echo, started later, still gets it
    thread_ = std::thread([this] {
      for (std::uint64_t frame = 1; !stop_; ++frame) {
        const PoseSample sample = testing::MakePose(frame);
        {
          std::lock_guard lock(mutex_);
          sent_[frame] = sample;
        }
        publisher_->PublishPose(sample);
        std::this_thread::sleep_for(10ms);
      }
    });
  }
  ~RecordingPublisher() {
    stop_ = true;
    thread_.join();
  }

  // What the Node test compares the recordings with.
  void WriteExpected(const std::filesystem::path& path) const {
    nlohmann::json frames = nlohmann::json::object();
    {
      std::lock_guard lock(mutex_);
      for (const auto& [frame, sample] : sent_) frames[std::to_string(frame)] = PoseJson(sample);
    }
    const StatusSample s = testing::MakeStatus();
    const nlohmann::json status = {{"camera", kCamera},
                                   {"state", s.state},
                                   {"stalled_stage", s.stalled_stage},
                                   {"map_path", s.map_path},
                                   {"map_id", s.map_id},
                                   {"pending_map_id", s.pending_map_id},
                                   {"source", s.source},
                                   {"message", s.message},
                                   {"fps", s.fps},
                                   {"uptime_s", s.uptime_s},
                                   {"frames_captured", s.frames_captured},
                                   {"poses_published", s.poses_published},
                                   {"skipped_frames", s.skipped_frames},
                                   {"drops", s.drops},
                                   {"map_loading", s.map_loading}};
    nlohmann::json points = nlohmann::json::array();
    for (const Eigen::Vector3d& p : MapPoints()) points.push_back({p.x(), p.y(), p.z()});
    std::ofstream(path) << nlohmann::json{
        {"camera", kCamera},
        {"frame_id", "map"},
        {"frames", frames},
        {"map_points", points},
        {"status", status}}.dump(1);
  }

 private:
  std::unique_ptr<Publisher> publisher_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  mutable std::mutex mutex_;
  std::map<std::uint64_t, PoseSample> sent_;
};

class EchoMcapTest : public ::testing::Test {
 protected:
  void TearDown() override { publisher_.WriteExpected(OutputDir() / (Name() + ".expected.json")); }
  static std::string Name() {
    return ::testing::UnitTest::GetInstance()->current_test_info()->name();
  }
  RecordingPublisher publisher_;
};

// Reads stdout until the end, so that a full pipe never blocks echo.
int Drain(testing::Child* echo, int* lines, std::chrono::seconds timeout) {
  std::string line;
  while (echo->ReadLine(&line, timeout)) ++*lines;
  return echo->Wait(5s);
}

TEST_F(EchoMcapTest, CameraUntilCount) {
  const std::filesystem::path path = FreshOutput(Name() + ".mcap");
  testing::Child echo({SextantBinary(), "echo", "--domain", std::to_string(kDomain), "--camera",
                       kCamera, "--count", "20", "--timeout", "20", "--format", "jsonl", "--mcap",
                       path.string()});
  int lines = 0;
  const int exit_code = Drain(&echo, &lines, 20s);
  const std::string err = echo.ReadAllStderr();
  EXPECT_EQ(exit_code, 0) << err;
  EXPECT_EQ(lines, 20) << err;
  EXPECT_NE(err.find("recorded to " + path.string()), std::string::npos) << err;
  EXPECT_TRUE(std::filesystem::exists(path)) << err;
  EXPECT_FALSE(std::filesystem::exists(path.string() + ".part"));
}

// Records rt/<camera>/pose until `signal` arrives, after 10 samples.
void RecordPoseUntil(int signal, const std::string& name) {
  const std::filesystem::path path = FreshOutput(name + ".mcap");
  testing::Child echo({SextantBinary(), "echo", "--domain", std::to_string(kDomain), "--topic",
                       std::string("rt/") + kCamera + "/pose", "--reliable", "--mcap",
                       path.string()});
  std::string line;
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(echo.ReadLine(&line, 10s)) << echo.ReadAllStderr();
  echo.Signal(signal);
  int lines = 0;
  const int exit_code = Drain(&echo, &lines, 5s);
  const std::string err = echo.ReadAllStderr();
  EXPECT_EQ(exit_code, 0) << err;
  EXPECT_TRUE(std::filesystem::exists(path)) << err;
  EXPECT_FALSE(std::filesystem::exists(path.string() + ".part"));
}

TEST_F(EchoMcapTest, RosPoseUntilSigint) { RecordPoseUntil(SIGINT, Name()); }
TEST_F(EchoMcapTest, RosPoseUntilSigterm) { RecordPoseUntil(SIGTERM, Name()); }

TEST_F(EchoMcapTest, RosPoseCovUntilTimeout) {
  const std::filesystem::path path = FreshOutput(Name() + ".mcap");
  testing::Child echo({SextantBinary(), "echo", "--domain", std::to_string(kDomain), "--topic",
                       std::string("rt/") + kCamera + "/pose_cov", "--timeout", "5", "--format",
                       "none", "--mcap", path.string(), "--mcap-chunk-kib", "4"});
  int lines = 0;
  const int exit_code = Drain(&echo, &lines, 10s);
  const std::string err = echo.ReadAllStderr();
  EXPECT_EQ(exit_code, 0) << err;
  EXPECT_EQ(lines, 0) << "--format none prints no sample";
  // 5 s, not less: under load (a CI build beside it) 2 s once gave too few samples.
  EXPECT_GT(std::filesystem::file_size(path), 3 * 4096u) << "several chunks, for the reader";
  EXPECT_TRUE(std::filesystem::exists(path)) << err;
  EXPECT_FALSE(std::filesystem::exists(path.string() + ".part"));
}

// A full disk mid-recording, as the file size limit makes it (echo inherits the limit and the
// ignored SIGXFSZ): echo stops, exits 1 naming the file, and leaves nothing.
TEST_F(EchoMcapTest, DiskErrorMidRecordingLeavesNothing) {
  const std::filesystem::path path = FreshOutput(Name() + ".mcap");
  sextant::testing::FileSizeLimit disk_full(4096);
  testing::Child echo({SextantBinary(), "echo", "--domain", std::to_string(kDomain), "--topic",
                       std::string("rt/") + kCamera + "/pose_cov", "--timeout", "10", "--format",
                       "none", "--mcap", path.string(), "--mcap-chunk-kib", "1"});
  disk_full.Lift();
  const auto start = std::chrono::steady_clock::now();
  const int exit_code = echo.Wait(15s);
  const std::string err = echo.ReadAllStderr();
  EXPECT_EQ(exit_code, 1) << err;
  EXPECT_LT(std::chrono::steady_clock::now() - start, 8s) << "did not stop at the error";
  EXPECT_NE(err.find("recording to " + path.string() + " failed"), std::string::npos) << err;
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_FALSE(std::filesystem::exists(path.string() + ".part"));
}

TEST(EchoMcapErrorTest, RefusedPathFailsBeforeSubscribingAndWritesNothing) {
  const std::filesystem::path path = "/nonexistent/sextant-record/x.mcap";
  testing::Child echo({SextantBinary(), "echo", "--domain", std::to_string(kDomain), "--timeout",
                       "5", "--mcap", path.string()});
  const auto start = std::chrono::steady_clock::now();
  const int exit_code = echo.Wait(5s);
  const std::string err = echo.ReadAllStderr();
  EXPECT_EQ(exit_code, 1) << err;
  EXPECT_LT(std::chrono::steady_clock::now() - start, 3s) << "waited for samples first";
  EXPECT_NE(err.find(path.string()), std::string::npos) << err;
  EXPECT_EQ(err.find("summary:"), std::string::npos) << "subscribed first: " << err;
  EXPECT_FALSE(std::filesystem::exists(path.parent_path()));
}

// The definitions the recorder can write, for the Node test to parse with @foxglove/rosmsg.
TEST(Ros2SchemasTest, WriteEveryDefinition) {
  nlohmann::json definitions = nlohmann::json::object();
  for (const std::string& type : record::KnownRos2Types()) {
    const std::optional<std::string> text = record::Ros2MessageDefinition(type);
    ASSERT_TRUE(text) << type;
    definitions[type] = *text;
  }
  EXPECT_EQ(definitions.size(), 7u);
  EXPECT_FALSE(record::Ros2MessageDefinition("geometry_msgs/msg/Point")) << "not top level";
  EXPECT_FALSE(record::Ros2MessageDefinition("geometry_msgs/PoseStamped")) << "no /msg/";
  std::ofstream(OutputDir() / "ros2_schemas.json") << definitions.dump(1);
}

}  // namespace
}  // namespace sextant::dds
