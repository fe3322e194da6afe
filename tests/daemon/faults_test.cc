// sextantd under faults: the camera unplugged and back, a stage that stalls, a SIGKILL, a
// replay with broken frames. Each keeps the daemon alive and reporting.
#include <algorithm>
#include <cstdlib>

#include "daemon_fixture.h"
#include "notify_socket.h"

namespace sextant {
namespace {

// The fake camera (YUYV, frames of the scene's video) unplugs at frame 30 for 800 ms: the
// daemon reports camera_lost, reopens with backoff and tracks again; no thread dies.
TEST_F(DaemonTest, CameraUnpluggedAndBackResumesPoses) {
  Subscribe(151, "unplug");
  const std::string device = "fake:" + (scene_ / "desk/video/rgb.txt").string() +
                             "?formats=YUYV&unplug_at=30&unplug_ms=800";
  const std::string source = "source:\n  type: v4l2\n  v4l2:\n    device: \"" + device +
                             "\"\n    fps: 30\n    reopen_min_ms: 50\n    reopen_max_ms: 400\n";
  auto daemon = Start(WriteConfig(151, "unplug", false, "", source));
  ASSERT_TRUE(WaitFor([&] { return received_.HasStatus("camera_lost"); }, 30s)) << daemon->Log();
  const std::size_t at_loss = received_.pose_count();
  ASSERT_TRUE(WaitFor([&] { return received_.pose_count() >= at_loss + 15; }, 20s))
      << "no poses after the camera came back\n"
      << daemon->Log();
  EXPECT_TRUE(daemon->running());
  daemon->Signal(SIGTERM);
  const std::optional<int> code = daemon->Wait(15s);
  ASSERT_TRUE(code.has_value()) << daemon->Log();
  EXPECT_EQ(*code, 0) << daemon->Log();
  std::lock_guard lock(received_.mutex);
  int tracked_after = 0;
  for (std::size_t i = at_loss; i < received_.poses.size(); ++i) {
    tracked_after += received_.poses[i].pose.state != dds::TrackingState::kLost;
  }
  EXPECT_GE(tracked_after, 10) << "tracked poses after the camera returned";
  for (std::size_t i = 1; i < received_.poses.size(); ++i) {
    EXPECT_GT(received_.poses[i].pose.frame, received_.poses[i - 1].pose.frame);
  }
  EXPECT_NE(daemon->Log().find("camera_lost"), std::string::npos) << daemon->Log();
}

// A stage stuck on one frame: the watchdog pings stop while it is stuck (systemd would restart
// the service), the status names the stage, and pings resume when it gets going again. The
// bounds leave room for a slow, shared machine, where an ordinary frame of another stage may
// also pass the stall timeout now and then.
TEST_F(DaemonTest, StalledStageStopsTheWatchdogAndIsReported) {
  Subscribe(152, "staller");
  testing::NotifySocket notify(scratch_.path() / "notify.sock");
  ASSERT_TRUE(notify.bound());
  setenv("NOTIFY_SOCKET", (scratch_.path() / "notify.sock").c_str(), 1);
  setenv("WATCHDOG_USEC", "200000", 1);
  constexpr double kStallS = 6.0;
  constexpr double kStallTimeoutS = 2.0;
  setenv("SEXTANT_TEST_STALL", "extract:20:6000", 1);
  auto daemon = Start(WriteConfig(152, "staller", true, "", "", "  stall_timeout_ms: 2000\n"));
  unsetenv("NOTIFY_SOCKET");
  unsetenv("WATCHDOG_USEC");
  unsetenv("SEXTANT_TEST_STALL");
  ASSERT_TRUE(WaitFor([&] { return received_.HasStalled("extract"); }, 60s)) << daemon->Log();
  ASSERT_TRUE(WaitFor([&] { return received_.pose_count() >= 40; }, 60s)) << daemon->Log();
  daemon->Signal(SIGTERM);
  ASSERT_TRUE(daemon->Wait(15s).has_value()) << daemon->Log();
  const std::vector<testing::NotifySocket::Message> messages = notify.messages();
  bool ready = false;
  std::vector<std::chrono::steady_clock::time_point> pings;
  for (const auto& m : messages) {
    ready |= m.text.find("READY=1") != std::string::npos;
    if (m.text.find("WATCHDOG=1") != std::string::npos) pings.push_back(m.time);
  }
  EXPECT_TRUE(ready);
  ASSERT_GE(pings.size(), 4u);
  // Pings every ~100 ms (half of WATCHDOG_USEC) except across the stall: one gap of about the
  // stall minus the stall timeout (6 s - 2 s), far beyond the 200 ms watchdog, then pings again.
  double longest = 0;
  std::size_t longest_end = 0;
  for (std::size_t i = 1; i < pings.size(); ++i) {
    const double gap = std::chrono::duration<double>(pings[i] - pings[i - 1]).count();
    if (gap > longest) {
      longest = gap;
      longest_end = i;
    }
  }
  EXPECT_GT(longest, 0.75 * (kStallS - kStallTimeoutS))
      << "the watchdog kept being pinged during the stall";
  EXPECT_LT(longest, kStallS + 10.0) << "pings did not resume soon after the stall";
  EXPECT_LT(longest_end + 2, pings.size()) << "pings did not resume after the stall";
  EXPECT_NE(daemon->Log().find("the extract stage has been stuck"), std::string::npos)
      << daemon->Log();
}

// A stop that cannot finish (a stage stuck far longer than the stop timeout) ends the process
// with exit code 1 and a log that names what it waited for, instead of hanging until systemd
// kills it.
TEST_F(DaemonTest, StopThatHangsIsBoundedAndSaysWhy) {
  Subscribe(154, "stuck");
  setenv("SEXTANT_TEST_STALL", "extract:10:60000", 1);
  // A stall timeout well above a sanitized build's slowest frame, so that only the hook stalls.
  auto daemon = Start(WriteConfig(154, "stuck", true, "", "",
                                  "  stall_timeout_ms: 2000\n  stop_timeout_ms: 500\n"));
  unsetenv("SEXTANT_TEST_STALL");
  ASSERT_TRUE(WaitFor([&] { return received_.HasStalled("extract"); }, 60s)) << daemon->Log();
  const auto sent = std::chrono::steady_clock::now();
  daemon->Signal(SIGTERM);
  const std::optional<int> code = daemon->Wait(15s);
  ASSERT_TRUE(code.has_value()) << daemon->Log();
  EXPECT_EQ(*code, 1) << daemon->Log();
  EXPECT_LT(std::chrono::steady_clock::now() - sent, 10s) << "the stop was not bounded";
  const std::string log = daemon->Log();
  EXPECT_NE(log.find("stop timed out after 500 ms while stopping the pipeline"), std::string::npos)
      << log;
  EXPECT_NE(log.find("(stalled: extract; threads still running: "), std::string::npos) << log;
  EXPECT_NE(log.find("extract, locate, publish)"), std::string::npos) << log;
}

// A SIGKILL skips every clean-up: the next start must still work, and the daemon must have had
// nothing in /dev/shm that a SIGKILL could leave behind (the loopback profile is UDP only). Only
// this process's files count: other DDS programs may have theirs there.
TEST_F(DaemonTest, StartsAgainAfterSigkill) {
  Subscribe(153, "killed");
  {
    auto first = Start(WriteConfig(153, "killed", true));
    ASSERT_TRUE(WaitFor([&] { return received_.pose_count() >= 5; }, 30s)) << first->Log();
    const std::vector<std::string> shm = testing::DevShmFilesOfProcess(first->pid());
    EXPECT_TRUE(shm.empty()) << "sextantd on the loopback profile uses " << *shm.begin();
    first->Signal(SIGKILL);
    ASSERT_TRUE(first->Wait(15s).has_value());
  }
  const std::size_t before = received_.pose_count();
  auto second = Start(WriteConfig(153, "killed", true));
  ASSERT_TRUE(WaitFor([&] { return received_.pose_count() >= before + 10; }, 30s)) << second->Log();
  second->Signal(SIGTERM);
  const std::optional<int> code = second->Wait(15s);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 0) << second->Log();
}

// A replay list with a corrupt JPEG, a zero-byte file and a missing file among good frames:
// each is counted and skipped, every other frame is located.
TEST_F(DaemonTest, ReplaySkipsBrokenFramesAndLocatesTheRest) {
  const std::filesystem::path dir = scratch_.path() / "broken";
  std::filesystem::create_directories(dir);
  std::ifstream list(scene_ / "desk/video/rgb.txt");
  std::ofstream out(dir / "rgb.txt");
  std::string line;
  int index = 0;
  while (std::getline(list, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    std::string time, name;
    s >> time >> name;
    if (index >= 30) break;
    const std::string frame = std::to_string(index) + ".png";
    if (index == 10) {
      std::ofstream(dir / "10.jpg") << "\xff\xd8\xff\xe0 not really a JPEG";
      out << time << " 10.jpg\n";
    } else if (index == 15) {
      std::ofstream(dir / frame);  // zero bytes
      out << time << " " << frame << "\n";
    } else if (index == 20) {
      out << time << " missing.png\n";
    } else {
      std::filesystem::copy_file(scene_ / "desk/video" / name, dir / frame);
      out << time << " " << frame << "\n";
    }
    ++index;
  }
  out.close();
  Subscribe(154, "broken");
  auto daemon = Start(WriteConfig(154, "broken", false, "", ReplaySource(dir / "rgb.txt", false)));
  const std::optional<int> code = daemon->Wait(60s);
  ASSERT_TRUE(code.has_value()) << daemon->Log();
  EXPECT_EQ(*code, 0) << daemon->Log();
  WaitFor([&] { return received_.pose_count() >= 27; }, 2s);
  std::lock_guard lock(received_.mutex);
  ASSERT_EQ(received_.poses.size(), 27u) << daemon->Log();
  int tracked = 0;
  for (const dds::ReceivedPose& p : received_.poses) {
    EXPECT_NE(p.pose.frame, 10u);
    EXPECT_NE(p.pose.frame, 15u);
    EXPECT_NE(p.pose.frame, 20u);
    tracked += p.pose.state != dds::TrackingState::kLost;
  }
  EXPECT_GE(tracked, 25);
  ASSERT_FALSE(received_.statuses.empty());
  EXPECT_EQ(received_.statuses.back().skipped_frames, 3u);
  const std::string log = daemon->Log();
  for (const char* name : {"10.jpg", "15.png", "missing.png"}) {
    EXPECT_NE(log.find(name), std::string::npos) << "the log names " << name << "\n" << log;
  }
}

}  // namespace
}  // namespace sextant
