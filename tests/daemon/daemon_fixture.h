// The fixture of the sextantd end-to-end tests: a real process on a config of its own, real
// DDS subscribers on loopback, the scene made by make_scene.sh.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <functional>
#include <mutex>

#include "process.h"
#include "sextant/dds/subscriber.h"
#include "sextant/evaluation/tum_trajectory.h"
#include "sextant/testing/build_paths.h"
#include "sextant/testing/data.h"
#include "sextant/testing/dev_shm.h"

namespace sextant {

using namespace std::chrono_literals;

// Collects what the subscribers receive.
struct Received {
  std::mutex mutex;
  std::vector<dds::ReceivedPose> poses;
  std::vector<dds::StatusSample> statuses;
  std::vector<std::chrono::steady_clock::time_point> status_times;  // when each arrived
  std::size_t pose_count() {
    std::lock_guard lock(mutex);
    return poses.size();
  }
  void Clear() {
    std::lock_guard lock(mutex);
    poses.clear();
    statuses.clear();
    status_times.clear();
  }
  bool HasStatus(const std::string& state, const std::string& message_part = "") {
    std::lock_guard lock(mutex);
    return std::any_of(statuses.begin(), statuses.end(), [&](const dds::StatusSample& s) {
      return s.state == state && s.message.find(message_part) != std::string::npos;
    });
  }
  // A status said "stalled" and named `stage`.
  bool HasStalled(const std::string& stage) {
    std::lock_guard lock(mutex);
    return std::any_of(statuses.begin(), statuses.end(), [&](const dds::StatusSample& s) {
      return s.state == "stalled" && s.stalled_stage == stage;
    });
  }
};

class DaemonTest : public ::testing::Test {
 protected:
  void SetUp() override {
    scene_ = (testing::BinaryDir() / SEXTANT_TEST_SCENE_FROM_BINARY).lexically_normal();
    ASSERT_TRUE(std::filesystem::exists(scene_ / "desk.smap"))
        << scene_
        << " has no desk.smap: tests/daemon/make_scene.sh makes it (ctest runs it as "
           "the fixture daemon/scene)";
    binary_ = testing::BinaryDir() / "daemon/sextantd";
    source_ = testing::SourceDir();
    ASSERT_TRUE(std::filesystem::exists(binary_)) << binary_;
    map_ = scratch_.path() / "map.smap";
    std::filesystem::copy_file(scene_ / "desk.smap", map_);
  }

  // A config replaying the scene's video; `extra` is appended (YAML), `pipeline` and `dds` go
  // into their sections.
  std::filesystem::path WriteConfig(int domain, const std::string& camera, bool loop,
                                    const std::string& extra = "", const std::string& source = "",
                                    const std::string& pipeline = "", const std::string& dds = "") {
    const std::filesystem::path path = scratch_.path() / "sextant.yaml";
    std::ofstream out(path);
    out << "camera_name: " << camera << "\nmap: " << map_.string() << "\n"
        << (source.empty() ? ReplaySource(scene_ / "desk/video/rgb.txt", loop) : source)
        << "pipeline:\n  drop_policy: lossless\n"
        // A stop that hangs outlives the tests' waits, so that they print every thread's stack.
        << (pipeline.find("stop_timeout_ms") == std::string::npos ? "  stop_timeout_ms: 30000\n"
                                                                  : "")
        << pipeline << "dds:\n  domain: " << domain
        << "\n  profiles: " << (source_ / "config/dds/sextant-loopback.xml")
        << "\n  wait_for_readers: 1\n"
        << dds << "status:\n  period_ms: 200\n"
        << extra;
    return path;
  }

  static std::string ReplaySource(const std::filesystem::path& path, bool loop) {
    std::ostringstream s;
    s << "source:\n  type: replay\n  replay:\n    path: " << path
      << "\n    pacing: fixed\n    fps: 30\n    loop: " << (loop ? "true" : "false") << "\n";
    return s.str();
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
          received_.status_times.push_back(std::chrono::steady_clock::now());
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

}  // namespace sextant
