// Several cameras in one sextantd: one map, one participant, a pipeline each. Each camera is
// tracked as a lone daemon tracks it, and one camera's loss leaves the others running. A rig
// (the rendered three-camera rig of make_rig_scenes.sh) is tracked as one body: better than its
// best camera, with a camera covered, and with a camera out of sync.
#include <algorithm>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <regex>

#include "config.h"
#include "daemon_fixture.h"
#include "sextant/core/statistics.h"
#include "sextant/testing/time_scale.h"

namespace sextant {
namespace {

using namespace std::chrono_literals;

// What one camera received, by camera name.
struct ByCamera {
  std::mutex mutex;
  std::map<std::string, std::vector<dds::ReceivedPose>> poses;
  std::map<std::string, std::vector<dds::StatusSample>> statuses;
  std::size_t count(const std::string& camera) {
    std::lock_guard lock(mutex);
    return poses[camera].size();
  }
  bool HasState(const std::string& camera, const std::string& state) {
    std::lock_guard lock(mutex);
    for (const auto& s : statuses[camera]) {
      if (s.state == state) return true;
    }
    return false;
  }
};

class CamerasTest : public DaemonTest {
 protected:
  // A reliable subscriber of every camera's rich topics.
  std::unique_ptr<dds::Subscriber> SubscribeAll(int domain, ByCamera* into) {
    dds::SubscriberOptions options;
    options.domain = domain;
    options.profiles = source_ / "config/dds/sextant-loopback.xml";
    options.reliable = true;
    return dds::Subscriber::Create(
        options,
        [into](const dds::ReceivedPose& p) {
          std::lock_guard lock(into->mutex);
          into->poses[p.camera].push_back(p);
        },
        [into](const std::string& camera, const dds::StatusSample& s) {
          std::lock_guard lock(into->mutex);
          into->statuses[camera].push_back(s);
        });
  }

  // The scene's video frames [first, last) as an rgb.txt of their own (beside the frames).
  std::filesystem::path Part(const std::string& name, int first, int last) {
    std::ifstream in(scene_ / "desk/video/rgb.txt");
    const std::filesystem::path list = scratch_.path() / (name + ".txt");
    std::ofstream out(list);
    std::string line;
    int frame = 0;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') continue;
      std::istringstream fields(line);
      std::string stamp, file;
      fields >> stamp >> file;
      if (frame >= first && frame < last)
        out << stamp << ' ' << (scene_ / "desk/video" / file).string() << '\n';
      ++frame;
    }
    return list;
  }

  // sextantd on the fixture's config with `cameras` (--replay LIST --camera-name NAME each) at
  // --fps max: every frame tracked (lossless); returns the poses by camera.
  std::map<std::string, std::vector<dds::ReceivedPose>> Run(
      int domain, const std::vector<std::pair<std::string, std::filesystem::path>>& cameras,
      std::size_t frames) {
    ByCamera received;
    auto subscriber = SubscribeAll(domain, &received);
    std::vector<std::string> argv = {binary_.string(), "--config",
                                     WriteConfig(domain, "unused", false).string(), "--fps", "max"};
    for (const auto& [name, list] : cameras) {
      for (const std::string& arg :
           {std::string("--replay"), list.string(), std::string("--camera-name"), name}) {
        argv.push_back(arg);
      }
    }
    testing::Process daemon(argv, scratch_.path() / (cameras.front().first + ".log"));
    const std::optional<int> code = daemon.Wait(testing::Scaled(120s));
    EXPECT_TRUE(code.has_value()) << daemon.Log();
    EXPECT_EQ(code.value_or(-1), 0) << daemon.Log();
    for (const auto& camera : cameras) {
      EXPECT_TRUE(WaitFor([&] { return received.count(camera.first) >= frames; }, 5s))
          << camera.first << ": " << received.count(camera.first) << " poses\n"
          << daemon.Log();
    }
    std::lock_guard lock(received.mutex);
    return received.poses;
  }

  const std::vector<Rigid3> Truth() {
    return ReadWorldFromCam(scene_ / "desk/video/groundtruth.txt");
  }
};

double DegreesBetween(const Rigid3& a, const Rigid3& b) {
  return a.rotation.angularDistance(b.rotation) * 180 / M_PI;
}

// The first "done when": two replays in one daemon, each tracked as a lone daemon
// tracks it (every frame, the same poses).
TEST_F(CamerasTest, TwoReplaysInOneDaemonAreEachTrackedAsALoneDaemonTracksThem) {
  const std::filesystem::path first = Part("first", 0, 30), second = Part("second", 30, 60);
  const auto lone_a = Run(161, {{"a", first}}, 30);
  const auto lone_b = Run(162, {{"b", second}}, 30);
  const auto both = Run(163, {{"a", first}, {"b", second}}, 30);
  const std::vector<Rigid3> truth = Truth();
  for (const auto& [name, lone, offset] :
       {std::tuple{"a", &lone_a, 0}, std::tuple{"b", &lone_b, 30}}) {
    SCOPED_TRACE(name);
    ASSERT_EQ(lone->count(name), 1u);
    ASSERT_EQ(both.count(name), 1u);
    const std::vector<dds::ReceivedPose>& alone = lone->at(name);
    const std::vector<dds::ReceivedPose>& together = both.at(name);
    ASSERT_EQ(alone.size(), 30u);
    ASSERT_EQ(together.size(), 30u);
    int tracked_alone = 0, tracked_together = 0;
    double worst_deg = 0, worst_m = 0, worst_truth_deg = 0;
    for (std::size_t i = 0; i < 30; ++i) {
      ASSERT_EQ(together[i].pose.frame, i) << "out of order";
      ASSERT_EQ(alone[i].pose.frame, i);
      const bool a = alone[i].pose.state != dds::TrackingState::kLost;
      const bool t = together[i].pose.state != dds::TrackingState::kLost;
      tracked_alone += a;
      tracked_together += t;
      if (!a || !t) continue;
      worst_deg = std::max(
          worst_deg, DegreesBetween(alone[i].pose.world_from_cam, together[i].pose.world_from_cam));
      worst_m = std::max(worst_m, (alone[i].pose.world_from_cam.translation -
                                   together[i].pose.world_from_cam.translation)
                                      .norm());
      worst_truth_deg = std::max(
          worst_truth_deg, DegreesBetween(together[i].pose.world_from_cam, truth[offset + i]));
    }
    RecordProperty(std::string(name) + "_worst_difference_deg", std::to_string(worst_deg));
    RecordProperty(std::string(name) + "_worst_difference_mm", std::to_string(worst_m * 1000));
    EXPECT_GE(tracked_alone, 28);
    EXPECT_EQ(tracked_together, tracked_alone);
    // The same frames through the same map: the same poses (RANSAC is seeded per frame; measured
    // identical, the bounds leave room for the last bits of a different thread count).
    EXPECT_LT(worst_deg, 1e-3);
    EXPECT_LT(worst_m, 1e-5);
    EXPECT_LT(worst_truth_deg, 0.5);
  }
}

// One camera unplugged for good: it reports camera_lost while the other keeps its rate and
// its ok state; the watchdog keeps pinging (one camera still works).
TEST_F(CamerasTest, OneCameraLostLeavesTheOtherTrackingAtItsRate) {
  constexpr int kDomain = 164;
  ByCamera received;
  auto subscriber = SubscribeAll(kDomain, &received);
  const std::string lost = "fake:" + (scene_ / "desk/video/rgb.txt").string() +
                           "?formats=YUYV&unplug_at=150&unplug_ms=600000";
  const std::filesystem::path config = WriteConfig(
      kDomain, "unused", false,
      "cameras:\n"
      "  - name: steady\n    source:\n      type: replay\n      replay: {path: " +
          (scene_ / "desk/video/rgb.txt").string() +
          ", pacing: fixed, fps: 30, loop: true}\n"
          "  - name: unplugged\n    source:\n      type: v4l2\n      v4l2: {device: \"" +
          lost + "\", fps: 30, reopen_min_ms: 50, reopen_max_ms: 200}\n",
      "\n");
  // The fixture's config names a single camera (its source is left out above); the list
  // replaces it.
  {
    std::ifstream in(config);
    std::stringstream text;
    text << in.rdbuf();
    std::string yaml = text.str();
    yaml.erase(0, yaml.find('\n') + 1);  // camera_name
    std::ofstream(config) << yaml;
  }
  auto daemon = Start(config);
  // The steady camera's rate while both stream (the other unplugs at its 150th frame, 5 s in),
  // from when its poses arrived (lossless, a late replay's stamps keep their schedule), then
  // while the other is lost: a machine shared with other tests, or a sanitizer, slows both
  // alike.
  ASSERT_TRUE(WaitFor([&] { return received.HasState("unplugged", "camera_lost"); }, 60s))
      << daemon->Log();
  const auto before_time = std::chrono::steady_clock::now();
  const std::size_t before = received.count("steady");
  double both_fps = 0;
  {
    std::lock_guard lock(received.mutex);
    const auto& poses = received.poses["steady"];
    if (poses.size() >= 3) {
      both_fps = static_cast<double>(poses.size() - 1) /
                 (static_cast<double>(poses.back().receive_realtime_ns -
                                      poses.front().receive_realtime_ns) *
                  1e-9);
    }
  }
  // At least 3 s and about 20 of its frames: under ASan on a loaded machine it ran at 3 fps,
  // where one frame more or less in a 3 s window is 14 %.
  ASSERT_GT(both_fps, 0) << daemon->Log();
  std::this_thread::sleep_for(std::chrono::duration<double>(std::clamp(20 / both_fps, 3.0, 20.0)));
  const std::size_t after = received.count("steady");
  const double fps =
      static_cast<double>(after - before) /
      std::chrono::duration<double>(std::chrono::steady_clock::now() - before_time).count();
  RecordProperty("steady_fps_while_both_stream", std::to_string(both_fps));
  RecordProperty("steady_fps_while_the_other_is_lost", std::to_string(fps));
  // Paced at 30 fps: measured 30.0 in both windows alone on the machine; against its own rate
  // while both streamed, since a shared machine or a sanitizer (5.7 fps under ASan) slows both.
  EXPECT_GT(fps, 0.8 * both_fps) << "the steady camera slowed down when the other was lost\n"
                                 << daemon->Log();
  {
    // And no stall: the longest gap between the steady camera's frames while the other is lost.
    std::lock_guard lock(received.mutex);
    const auto& poses = received.poses["steady"];
    std::int64_t longest_ns = 0;
    for (std::size_t i = before + 1; i < after && i < poses.size(); ++i) {
      longest_ns =
          std::max(longest_ns, poses[i].receive_realtime_ns - poses[i - 1].receive_realtime_ns);
    }
    RecordProperty("steady_longest_gap_ms", std::to_string(static_cast<double>(longest_ns) / 1e6));
    // No stall: at most five of its frame times while both streamed (and half a second).
    const double bound_s = std::max(0.5, 5 / both_fps);
    EXPECT_LT(static_cast<double>(longest_ns) * 1e-9, bound_s)
        << "s between two of the steady camera's frames";
  }
  EXPECT_TRUE(daemon->running());
  daemon->Signal(SIGTERM);
  const std::optional<int> code = daemon->Wait(15s);
  ASSERT_TRUE(code.has_value()) << daemon->Log();
  EXPECT_EQ(*code, 0) << daemon->Log();
  std::lock_guard lock(received.mutex);
  int tracked = 0;
  for (const auto& p : received.poses["steady"])
    tracked += p.pose.state != dds::TrackingState::kLost;
  EXPECT_GT(tracked, static_cast<int>(received.poses["steady"].size()) * 9 / 10);
  const auto& steady = received.statuses["steady"];
  ASSERT_FALSE(steady.empty());
  int steady_ok = 0;
  for (const auto& s : steady) steady_ok += s.state == "ok";
  EXPECT_GT(steady_ok, 0);
  for (const auto& s : steady) EXPECT_NE(s.state, "camera_lost");
  EXPECT_NE(daemon->Log().find("unplugged: state: camera_lost"), std::string::npos)
      << daemon->Log();
}

// The rendered rigs (tests/daemon/make_rig_scenes.sh): tri, and tri_late with `left` 20 ms late.
class RigTest : public CamerasTest {
 protected:
  void SetUp() override {
    CamerasTest::SetUp();
    rigs_ = (testing::BinaryDir() / SEXTANT_TEST_RIGS_FROM_BINARY).lexically_normal();
    ASSERT_TRUE(std::filesystem::exists(rigs_ / "tri/desk.smap"))
        << rigs_ << ": made by tests/daemon/make_rig_scenes.sh (ctest's daemon/rig_scenes)";
  }

  // rig.yaml's cameras: list with absolute paths, paced `pacing`; `lists` replaces a camera's
  // rgb.txt.
  static std::string Cameras(const std::filesystem::path& rig, const std::string& pacing,
                             const std::map<std::string, std::filesystem::path>& lists = {}) {
    std::ifstream in(rig / "rig.yaml");
    std::stringstream text;
    text << in.rdbuf();
    std::string yaml = text.str();
    yaml.erase(0, yaml.find("\ncameras:") + 1);  // after the header comment
    for (const auto& [name, list] : lists) {
      yaml = std::regex_replace(yaml, std::regex("path: " + name + "/rgb.txt"),
                                "path: " + list.string());
    }
    yaml = std::regex_replace(yaml, std::regex("path: (\\w+)/rgb.txt"),
                              "path: " + rig.string() + "/$1/rgb.txt");
    return std::regex_replace(yaml, std::regex("(path: [^,}]+)"), "$1, pacing: " + pacing);
  }

  // A config of `cameras`, a rig with `rig_extra` (its `rig:` section) or each camera alone.
  std::filesystem::path Config(int domain, const std::string& cameras, const std::string& rig_extra,
                               const std::string& file) {
    const std::filesystem::path path = scratch_.path() / file;
    std::ofstream(path) << "map: " << (rigs_ / "tri/desk.smap").string() << "\n"
                        << cameras << (rig_extra.empty() ? "" : "rig:\n" + rig_extra)
                        << "tf:\n  base_frame: base_link\n"
                        << "dds:\n  domain: " << domain
                        << "\n  profiles: " << (source_ / "config/dds/sextant-loopback.xml")
                        << "\n  wait_for_readers: 1\nstatus:\n  period_ms: 200\n";
    return path;
  }

  // Runs sextantd on `config` to the end of its replays; the poses by camera.
  std::map<std::string, std::vector<dds::ReceivedPose>> RunConfig(
      int domain, const std::filesystem::path& config, const std::string& wait_for,
      std::size_t count, std::string* log) {
    ByCamera received;
    auto subscriber = SubscribeAll(domain, &received);
    testing::Process daemon({binary_.string(), "--config", config.string()},
                            scratch_.path() / (config.stem().string() + ".log"));
    const std::optional<int> code = daemon.Wait(testing::Scaled(180s));
    EXPECT_TRUE(code.has_value()) << daemon.Log();
    EXPECT_EQ(code.value_or(-1), 0) << daemon.Log();
    EXPECT_TRUE(WaitFor([&] { return received.count(wait_for) >= count; }, 5s))
        << wait_for << ": " << received.count(wait_for) << " poses\n"
        << daemon.Log();
    *log = daemon.Log();
    std::lock_guard lock(received.mutex);
    return received.poses;
  }

  struct Accuracy {
    std::size_t poses = 0, tracked = 0;
    double median_deg = 0, median_m = 0;
  };
  // Against a TUM truth, by source time.
  static Accuracy Against(const std::vector<dds::ReceivedPose>& poses,
                          const std::vector<TimedPose>& truth) {
    Accuracy a;
    std::vector<double> degrees, metres;
    for (const auto& p : poses) {
      ++a.poses;
      if (p.pose.state == dds::TrackingState::kLost) continue;
      ++a.tracked;
      const auto near =
          std::min_element(truth.begin(), truth.end(), [&](const auto& x, const auto& y) {
            return std::abs(x.timestamp - p.pose.source_time_s) <
                   std::abs(y.timestamp - p.pose.source_time_s);
          });
      EXPECT_LT(std::abs(near->timestamp - p.pose.source_time_s), 1e-3) << "no truth at its time";
      const Rigid3 world_from = near->cam_from_world.Inverse();
      degrees.push_back(DegreesBetween(p.pose.world_from_cam, world_from));
      metres.push_back((p.pose.world_from_cam.translation - world_from.translation).norm());
    }
    if (!degrees.empty()) {
      a.median_deg = Median(degrees);
      a.median_m = Median(metres);
    }
    return a;
  }

  std::filesystem::path rigs_;
};

// The second "done when", first half: the rig's body is more accurate than the best of
// its cameras tracked alone, every frame set tracked.
TEST_F(RigTest, ARigIsMoreAccurateThanItsBestCameraAlone) {
  const std::filesystem::path rig = rigs_ / "tri/desk/rig";
  const daemon::DaemonConfig parsed =
      daemon::LoadConfig(Config(170, Cameras(rig, "max"), "  name: body\n", "parse.yaml"));
  double best_alone_deg = 1e9, best_alone_m = 1e9;
  for (std::size_t i = 0; i < parsed.cameras.size(); ++i) {
    const std::string name = parsed.cameras[i].name;
    // The camera alone: its own entry of the list, as a list of one.
    const std::string all = Cameras(rig, "max");
    const std::size_t from = all.find("  - name: " + name);
    const std::size_t to = all.find("  - name:", from + 1);
    const std::string alone =
        "cameras:\n" + all.substr(from, to == std::string::npos ? to : to - from);
    std::string log;
    const auto poses =
        RunConfig(171 + static_cast<int>(i),
                  Config(171 + static_cast<int>(i), alone, "", name + ".yaml"), name, 60, &log);
    const Accuracy a = Against(poses.at(name), ReadTumTrajectory(rig / name / "groundtruth.txt"));
    RecordProperty(name + "_alone_median_deg", std::to_string(a.median_deg));
    RecordProperty(name + "_alone_median_mm", std::to_string(a.median_m * 1000));
    EXPECT_EQ(a.poses, 60u) << name;
    best_alone_deg = std::min(best_alone_deg, a.median_deg);
    best_alone_m = std::min(best_alone_m, a.median_m);
  }
  std::string log;
  const auto poses = RunConfig(175, Config(175, Cameras(rig, "max"), "  name: body\n", "rig.yaml"),
                               "body", 60, &log);
  const Accuracy body = Against(poses.at("body"), ReadTumTrajectory(rig / "body_groundtruth.txt"));
  RecordProperty("rig_median_deg", std::to_string(body.median_deg));
  RecordProperty("rig_median_mm", std::to_string(body.median_m * 1000));
  RecordProperty("best_camera_alone_median_deg", std::to_string(best_alone_deg));
  EXPECT_EQ(body.poses, 60u);
  EXPECT_EQ(body.tracked, 60u);
  // A rotation error is the body's and each camera's alike: the body against the best camera.
  EXPECT_LT(body.median_deg, best_alone_deg) << log;
  // Each camera's pose from the body's, on its own topic, against its own truth.
  for (const daemon::CameraConfig& camera : parsed.cameras) {
    const Accuracy a =
        Against(poses.at(camera.name), ReadTumTrajectory(rig / camera.name / "groundtruth.txt"));
    EXPECT_EQ(a.tracked, 60u) << camera.name;
    EXPECT_NEAR(a.median_deg, body.median_deg, 1e-5) << camera.name;  // the truth's 9 decimals
    EXPECT_LT(a.median_m, best_alone_m * 1.5) << camera.name;
  }
  EXPECT_NE(log.find("rig body: 60 frame sets (60 complete)"), std::string::npos) << log;
}

// A covered lens (black frames): the rig stays tracked on the two others.
TEST_F(RigTest, ARigWithACameraCoveredStaysTracked) {
  const std::filesystem::path rig = rigs_ / "tri/desk/rig";
  const std::filesystem::path black = scratch_.path() / "black.png";
  cv::imwrite(black.string(), cv::Mat::zeros(480, 640, CV_8UC1));
  const std::filesystem::path covered = scratch_.path() / "covered.txt";
  {
    std::ifstream in(rig / "left/rgb.txt");
    std::ofstream out(covered);
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') continue;
      out << line.substr(0, line.find(' ')) << ' ' << black.string() << '\n';
    }
  }
  std::string log;
  const auto poses = RunConfig(
      176, Config(176, Cameras(rig, "max", {{"left", covered}}), "  name: body\n", "covered.yaml"),
      "body", 60, &log);
  const Accuracy body = Against(poses.at("body"), ReadTumTrajectory(rig / "body_groundtruth.txt"));
  RecordProperty("covered_rig_median_deg", std::to_string(body.median_deg));
  RecordProperty("covered_rig_median_mm", std::to_string(body.median_m * 1000));
  EXPECT_EQ(body.tracked, 60u) << log;
  EXPECT_LT(body.median_deg, 0.2);
  EXPECT_LT(body.median_m, 0.003);
  // The covered camera's pose still follows from the body's.
  EXPECT_EQ(Against(poses.at("left"), ReadTumTrajectory(rig / "left/groundtruth.txt")).tracked,
            60u);
}

// A camera beyond the sync window (20 ms late against 5 ms): it is in none of the others' sets
// (rule 2: docs/daemon.md, "Rig mode"); the others' sets and its own are each solved at their
// own time, all accurate.
TEST_F(RigTest, ACameraOutOfSyncIsSolvedAtItsOwnTime) {
  const std::filesystem::path rig = rigs_ / "tri_late/desk/rig";
  const std::filesystem::path config =
      Config(177, Cameras(rig, "max"), "  name: body\n  sync_window_ms: 5\n", "late.yaml");
  const daemon::DaemonConfig parsed = daemon::LoadConfig(config);
  std::string log;
  const auto poses = RunConfig(177, config, "body", 120, &log);
  // The body's truth at every set's time: the body's own file at the others' times, the late
  // camera's truth through its mounting at its own.
  std::vector<TimedPose> truth = ReadTumTrajectory(rig / "body_groundtruth.txt");
  for (const daemon::CameraConfig& camera : parsed.cameras) {
    if (camera.name != "left") continue;
    for (TimedPose p : ReadTumTrajectory(rig / "left/groundtruth.txt")) {
      p.cam_from_world = camera.base_from_camera * p.cam_from_world;  // body_from_world
      truth.push_back(p);
    }
  }
  const Accuracy body = Against(poses.at("body"), truth);
  RecordProperty("late_rig_median_deg", std::to_string(body.median_deg));
  EXPECT_EQ(body.poses, 120u) << log;
  EXPECT_GE(body.tracked, 114u) << log;
  EXPECT_LT(body.median_deg, 0.2);
  EXPECT_NE(log.find("rig body: 120 frame sets (0 complete)"), std::string::npos) << log;
  EXPECT_NE(log.find("camera left missing from 60 sets"), std::string::npos) << log;
  EXPECT_NE(log.find("camera front missing from 60 sets"), std::string::npos) << log;
}

}  // namespace
}  // namespace sextant
