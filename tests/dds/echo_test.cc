// `sextant echo` as a user runs it, against a publisher in this process (domains 110..112).
#include <gtest/gtest.h>

#include <signal.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <thread>

#include "dds_test_util.h"
#include "sextant/dds/publisher.h"
#include "sextant/testing/build_paths.h"

namespace sextant::dds {
namespace {

using namespace std::chrono_literals;

std::string SextantBinary() { return (sextant::testing::BinaryDir() / "tools/sextant").string(); }

// Publishes a pose every 10 ms on its own thread while alive.
class BackgroundPublisher {
 public:
  BackgroundPublisher(int domain, const std::string& camera) {
    PublisherOptions options;
    options.domain = domain;
    options.camera = camera;
    options.profiles = testing::LoopbackProfile();
    publisher_ = Publisher::Create(options);
    thread_ = std::thread([this] {
      for (std::uint64_t frame = 1; !stop_; ++frame) {
        publisher_->PublishPose(testing::MakePose(frame));
        std::this_thread::sleep_for(10ms);
      }
    });
  }
  ~BackgroundPublisher() {
    stop_ = true;
    thread_.join();
  }

 private:
  std::unique_ptr<Publisher> publisher_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

TEST(EchoTest, CountPosesAsJsonLines) {
  BackgroundPublisher publisher(110, "echo_cam");
  const auto start = std::chrono::steady_clock::now();
  testing::Child echo({SextantBinary(), "echo", "--domain", "110", "--count", "5", "--timeout",
                       "10", "--format", "jsonl"});
  std::vector<nlohmann::json> lines;
  std::string line;
  while (echo.ReadLine(&line, 10s)) {
    if (lines.empty()) {
      std::cout << "[ measure  ] first line from sextant echo "
                << std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() -
                                                             start)
                       .count()
                << " ms after it started\n";
      // UDP only: the echo process maps nothing in /dev/shm either.
      EXPECT_EQ(testing::DevShmFilesOfProcess(echo.pid()), std::vector<std::string>{});
    }
    lines.push_back(nlohmann::json::parse(line, nullptr, /*allow_exceptions=*/false));
    EXPECT_FALSE(lines.back().is_discarded()) << "not JSON: " << line;
  }
  const int exit_code = echo.Wait(5s);
  const std::string err = echo.ReadAllStderr();
  EXPECT_EQ(exit_code, 0) << err;
  ASSERT_EQ(lines.size(), 5u) << err;
  std::uint64_t previous = 0;
  for (const nlohmann::json& j : lines) {
    ASSERT_TRUE(j.is_object());
    EXPECT_EQ(j["camera"], "echo_cam");
    EXPECT_EQ(j["topic"], "echo_cam/camera_pose");
    ASSERT_TRUE(j["frame"].is_number_unsigned());
    const std::uint64_t frame = j["frame"];
    EXPECT_GT(frame, previous);
    previous = frame;
    const PoseSample sent = testing::MakePose(frame);
    EXPECT_EQ(j["position"][0].get<double>(), sent.world_from_cam.translation.x());
    EXPECT_EQ(j["q_wxyz"][0].get<double>(), sent.world_from_cam.rotation.w());
    EXPECT_EQ(j["inliers"], sent.inliers);
    EXPECT_EQ(j["state"], std::string(TrackingStateName(sent.state)));
    EXPECT_EQ(j["stage_ms"]["total"].get<double>(), sent.latency.total_ms);
    EXPECT_GT(j["capture_to_receive_ms"].get<double>(), 0);
    EXPECT_EQ(j["covariance"].size(), 36u);
  }
  EXPECT_NE(err.find("summary: 5 sample(s)"), std::string::npos) << err;
  EXPECT_NE(err.find("p99"), std::string::npos) << err;
}

TEST(EchoTest, RosPoseTopicAsCsvUntilSigint) {
  BackgroundPublisher publisher(111, "ros_cam");
  testing::Child echo({SextantBinary(), "echo", "--domain", "111", "--topic", "rt/ros_cam/pose",
                       "--format", "csv", "--reliable", "--profiles",
                       testing::LoopbackProfile().string()});
  std::string header, row;
  ASSERT_TRUE(echo.ReadLine(&header, 5s));
  EXPECT_EQ(header.rfind("camera,topic,frame_id,stamp_ns,", 0), 0u) << header;
  ASSERT_TRUE(echo.ReadLine(&row, 5s)) << echo.ReadAllStderr();
  EXPECT_EQ(row.rfind("ros_cam,rt/ros_cam/pose,map,", 0), 0u) << row;
  echo.Signal(SIGINT);
  const int exit_code = echo.Wait(5s);
  const std::string err = echo.ReadAllStderr();
  EXPECT_EQ(exit_code, 0) << err;
  EXPECT_NE(err.find("summary: "), std::string::npos) << err;
}

TEST(EchoTest, TimeoutWithNothingPublishedFails) {
  for (const std::vector<std::string>& extra :
       {std::vector<std::string>{}, std::vector<std::string>{"--count", "5"}}) {
    std::vector<std::string> argv = {SextantBinary(), "echo", "--domain", "112", "--timeout", "1"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    testing::Child echo(argv);
    const int exit_code = echo.Wait(5s);
    const std::string err = echo.ReadAllStderr();
    EXPECT_EQ(exit_code, 1) << err;
    EXPECT_NE(err.find("error: echo: "), std::string::npos) << err;
    EXPECT_NE(err.find("within 1 s"), std::string::npos) << err;
  }
}

// A status topic as JSON lines: the keys of the view's status channel (one status JSON).
TEST(EchoTest, StatusAsJsonLinesHasTheViewsKeys) {
  PublisherOptions options;
  options.domain = 128;
  options.camera = "status_cam";
  options.profiles = testing::LoopbackProfile();
  auto publisher = Publisher::Create(options);
  std::atomic<bool> stop{false};
  std::thread thread([&] {
    StatusSample s;
    s.state = "tracking";
    s.fps = 29.5;
    s.drops[kDropLocate] = 3;
    while (!stop) {
      publisher->PublishStatus(s);
      std::this_thread::sleep_for(20ms);
    }
  });
  testing::Child echo({SextantBinary(), "echo", "--domain", "128", "--topic", "status_cam/status",
                       "--count", "2", "--timeout", "10", "--format", "jsonl", "--profiles",
                       testing::LoopbackProfile().string()});
  std::vector<nlohmann::json> lines;
  std::string line;
  while (echo.ReadLine(&line, 10s)) lines.push_back(nlohmann::json::parse(line));
  const int exit_code = echo.Wait(5s);
  stop = true;
  thread.join();
  EXPECT_EQ(exit_code, 0) << echo.ReadAllStderr();
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[0]["camera"], "status_cam");
  EXPECT_EQ(lines[0]["state"], "tracking");
  EXPECT_EQ(lines[0]["fps"].get<double>(), 29.5);
  EXPECT_EQ(lines[0]["drops"]["locate"], 3);
  EXPECT_TRUE(lines[0]["timestamp"]["sec"].is_number_integer());
  EXPECT_FALSE(lines[0].contains("status"));
}

TEST(EchoTest, BadArgumentsAreUsageErrors) {
  testing::Child bad_format({SextantBinary(), "echo", "--format", "xml"});
  EXPECT_EQ(bad_format.Wait(5s), 2);
  testing::Child bad_topic({SextantBinary(), "echo", "--topic", "/cam/pose", "--timeout", "1"});
  EXPECT_EQ(bad_topic.Wait(5s), 1);
  EXPECT_NE(bad_topic.ReadAllStderr().find("rt/cam/pose"), std::string::npos);
}

}  // namespace
}  // namespace sextant::dds
