// sextantd's readiness, reload and watchdog messages and its status and diagnostics, in the
// test's own process: a fake notifier records what systemd would hear.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "notifier.h"
#include "status_report.h"

namespace sextant::daemon {
namespace {

using ::testing::ElementsAre;
using ::testing::IsEmpty;
using ::testing::Pair;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

class FakeNotifier final : public Notifier {
 public:
  explicit FakeNotifier(std::chrono::microseconds watchdog = {}) : watchdog_(watchdog) {}
  void Notify(const std::string& message) override { messages.push_back(message); }
  std::chrono::microseconds WatchdogPeriod() override { return watchdog_; }
  std::vector<std::string> messages;

 private:
  std::chrono::microseconds watchdog_;
};

TEST(ServiceStateTest, ReadyAtTheFirstPoseOnly) {
  FakeNotifier notifier;
  ServiceState service(&notifier);
  EXPECT_FALSE(service.OnPublished(0));
  EXPECT_THAT(notifier.messages, IsEmpty());
  EXPECT_TRUE(service.OnPublished(1));
  EXPECT_FALSE(service.OnPublished(2));
  EXPECT_TRUE(service.ready());
  EXPECT_THAT(notifier.messages, ElementsAre("READY=1\nSTATUS=tracking"));
}

TEST(ServiceStateTest, ABurstOfReloadsIsOneReloadingAndOneReady) {
  FakeNotifier notifier;
  ServiceState service(&notifier);
  service.OnLoaderIdle();  // the first map: no reload was told
  EXPECT_THAT(notifier.messages, IsEmpty());
  service.OnReloadRequested();
  service.OnReloadRequested();
  service.OnReloadRequested();
  service.OnLoaderIdle();
  service.OnLoaderIdle();
  EXPECT_THAT(notifier.messages, ElementsAre("RELOADING=1", "READY=1"));
  service.Stopping();
  EXPECT_EQ(notifier.messages.back(), "STOPPING=1");
}

// systemd kills and restarts a daemon that stops pinging: a stalled stage must stop the pings
// even though the main loop still runs, and they resume once it moves again.
TEST(ServiceStateTest, TheWatchdogIsPingedAtHalfItsPeriodUnlessAStageIsStalled) {
  FakeNotifier notifier(std::chrono::seconds(2));
  ServiceState service(&notifier);
  const Clock::time_point t0 = Clock::now();
  int pings = 0;
  auto count = [&] {
    pings = 0;
    for (const std::string& m : notifier.messages) pings += m == "WATCHDOG=1";
    return pings;
  };
  for (int ms = 0; ms <= 3000; ms += 50) service.Tick(t0 + milliseconds(ms), false);
  EXPECT_EQ(count(), 4);  // at 0, 1, 2 and 3 s
  for (int ms = 3050; ms <= 9000; ms += 50) service.Tick(t0 + milliseconds(ms), true);
  EXPECT_EQ(count(), 4) << "no ping while stalled";
  service.Tick(t0 + milliseconds(9050), false);
  EXPECT_EQ(count(), 5) << "a ping as soon as the stall ends";

  FakeNotifier without;
  ServiceState unwatched(&without);
  for (int ms = 0; ms <= 3000; ms += 50) unwatched.Tick(t0 + milliseconds(ms), false);
  EXPECT_THAT(without.messages, IsEmpty()) << "no WatchdogSec: no pings";
}

DaemonConfig Config() {
  DaemonConfig config;
  config.cameras[0].name = "desk";
  config.map = "/var/lib/sextant/map.smap";
  return config;
}

StatusInputs Tracking(std::uint64_t published) {
  StatusInputs in;
  in.source = "replay /data/desk";
  in.last.published = published;
  in.last.ok = published;
  in.last.state = dds::TrackingState::kTracking;
  in.last.inliers = 120;
  for (std::size_t i = 0; i < LastFrame::kRecent; ++i) {
    in.last.recent_total_ms[i] = i < 100 ? 10.0f : 30.0f;  // 100 frames of 10 ms, 28 of 30
  }
  in.map_id = "abc123";
  return in;
}

TEST(StatusReporterTest, TheStateComesFromStallSourceAndLastVerdictInThatOrder) {
  StatusInputs in = Tracking(0);
  EXPECT_EQ(DaemonState(in), "starting");
  in.last.published = 5;
  EXPECT_EQ(DaemonState(in), "ok");
  in.last.state = dds::TrackingState::kWeak;
  EXPECT_EQ(DaemonState(in), "weak");
  in.last.state = dds::TrackingState::kLost;
  EXPECT_EQ(DaemonState(in), "lost");
  in.source_state = SourceState::kReopening;
  EXPECT_EQ(DaemonState(in), "camera_lost");
  in.stalled = Stage::kLocate;
  EXPECT_EQ(DaemonState(in), "stalled");
}

TEST(StatusReporterTest, TheStatusCarriesTheFiguresAndTheRateBetweenReports) {
  const DaemonConfig config = Config();
  StatusReporter reporter(config, config.cameras[0].name);
  StatusInputs in = Tracking(100);
  PipelineCounters counters;
  counters.stages[0].processed = 130;
  counters.stages[1].dropped = 7;
  counters.read_skipped = 2;
  in.counters = counters;
  in.pending_map_id = "def456";
  in.message = "map loaded";
  const Clock::time_point t0 = Clock::now();
  dds::StatusSample status = reporter.Status("ok", in, t0);
  EXPECT_EQ(status.fps, 0) << "no rate before a second report";
  in.last.published = 130;
  status = reporter.Status("ok", in, t0 + std::chrono::seconds(1));
  EXPECT_DOUBLE_EQ(status.fps, 30);
  EXPECT_EQ(status.state, "ok");
  EXPECT_EQ(status.map_path, "/var/lib/sextant/map.smap");
  EXPECT_EQ(status.map_id, "abc123");
  EXPECT_EQ(status.pending_map_id, "def456");
  EXPECT_EQ(status.message, "map loaded");
  EXPECT_EQ(status.source, "replay /data/desk");
  EXPECT_EQ(status.frames_captured, 130u);
  EXPECT_EQ(status.poses_published, 130u);
  EXPECT_EQ(status.skipped_frames, 2u);
  EXPECT_EQ(status.drops[1], 7u);
  EXPECT_EQ(status.stalled_stage, "");
  in.stalled = Stage::kExtract;
  EXPECT_EQ(reporter.Status("stalled", in, t0 + std::chrono::seconds(2)).stalled_stage, "extract");
}

TEST(StatusReporterTest, DiagnosticsLevelsMessagesAndValues) {
  const DaemonConfig config = Config();
  StatusReporter reporter(config, config.cameras[0].name);
  StatusInputs in = Tracking(200);
  dds::DiagnosticsSample d = reporter.Diagnostics("ok", in);
  EXPECT_EQ(d.level, dds::DiagnosticLevel::kOk);
  EXPECT_EQ(d.name, "sextant: desk");
  EXPECT_EQ(d.message, "tracking");
  EXPECT_EQ(d.hardware_id, "replay /data/desk");
  EXPECT_GT(d.stamp_ns, 0);
  auto value = [&](const std::string& key) {
    for (const auto& [k, v] : d.values) {
      if (k == key) return v;
    }
    return std::string("(none)");
  };
  EXPECT_EQ(value("latency_p50_ms"), "10.0");
  EXPECT_EQ(value("latency_p99_ms"), "30.0");
  EXPECT_EQ(value("inliers"), "120");
  EXPECT_EQ(value("map_id"), "abc123");
  EXPECT_EQ(value("odometry_received"), "(none)") << "only with a tf odometry frame";

  EXPECT_EQ(reporter.Diagnostics("weak", in).level, dds::DiagnosticLevel::kWarn);
  EXPECT_EQ(reporter.Diagnostics("starting", in).message, "starting");
  in.source_error = "VIDIOC_DQBUF: No such device";
  d = reporter.Diagnostics("camera_lost", in);
  EXPECT_EQ(d.level, dds::DiagnosticLevel::kError);
  EXPECT_EQ(d.message, "camera lost: VIDIOC_DQBUF: No such device");
  in.stalled = Stage::kLocate;
  EXPECT_EQ(reporter.Diagnostics("stalled", in).message, "the locate stage is stuck");
  EXPECT_EQ(reporter.Diagnostics("lost", in).message, "lost: no pose");

  in.odometry_received = 42;
  in.tf_skipped = 3;
  d = reporter.Diagnostics("ok", in);
  EXPECT_THAT(std::vector(d.values.end() - 2, d.values.end()),
              ElementsAre(Pair("odometry_received", "42"), Pair("tf_skipped", "3")));
  // The input counters, each under its name, after them.
  in.inputs = dds::InputCounters{};
  in.inputs->initial_pose_accepted = 2;
  in.inputs->initial_pose_not_finite = 7;
  in.inputs->odometry_jump = 5;
  d = reporter.Diagnostics("ok", in);
  EXPECT_EQ(value("initial_pose_accepted"), "2");
  EXPECT_EQ(value("initial_pose_not_finite"), "7");
  EXPECT_EQ(value("initial_pose_outside_map"), "0");
  EXPECT_EQ(value("odometry_jump"), "5");
  EXPECT_EQ(value("odometry_received"), "42");
  in.inputs.reset();
  // Only the frames published count: the ring's other slots are not latencies yet.
  d = reporter.Diagnostics("ok", Tracking(3));
  EXPECT_EQ(value("latency_p99_ms"), "10.0");
  d = reporter.Diagnostics("starting", Tracking(0));
  EXPECT_EQ(value("latency_p99_ms"), "0.0");
}

}  // namespace
}  // namespace sextant::daemon
