// sextantd with the shipped config on a rendered hand-held video with fast turns and motion blur
// (make_scene.sh --motion-blur, the fixture daemon/fast_turn_scene): paced at 30 fps, every
// frame's pose read by a real subscriber. Issue 34's goal: at least 99 % of the frames tracked,
// no gap without a pose over 0.5 s.
#include <fmt/format.h>

#include <numbers>

#include "daemon_fixture.h"
#include "sextant/evaluation/tum_trajectory.h"
#include "sextant/experiment/run_plots.h"

namespace sextant {
namespace {

using namespace std::chrono_literals;

TEST_F(DaemonTest, FastTurnsWithMotionBlurLoseAlmostNoFrame) {
  const std::filesystem::path scene =
      (testing::BinaryDir() / SEXTANT_TEST_FAST_TURNS_FROM_BINARY).lexically_normal();
  ASSERT_TRUE(std::filesystem::exists(scene / "desk.smap")) << scene;
  const std::vector<Rigid3> truth = ReadWorldFromCam(scene / "desk/video/groundtruth.txt");
  ASSERT_GT(truth.size(), 200u);
  // The video is what it claims: turns beyond 200 deg/s, blurred over half a frame time.
  std::vector<double> rate_deg_s(truth.size(), 0);
  for (std::size_t i = 1; i < truth.size(); ++i) {
    rate_deg_s[i] =
        truth[i].rotation.angularDistance(truth[i - 1].rotation) * 180 / std::numbers::pi * 30;
  }
  const std::size_t fast = static_cast<std::size_t>(
      std::count_if(rate_deg_s.begin(), rate_deg_s.end(), [](double r) { return r > 150; }));
  ASSERT_GE(*std::max_element(rate_deg_s.begin(), rate_deg_s.end()), 200);
  ASSERT_GE(fast, 8u);

  constexpr int kDomain = 152;
  Subscribe(kDomain, "fast");
  std::vector<std::string> args = {
      binary_.string(), "--config", (source_ / "config/sextant.yaml").string(), "--map",
      (scene / "desk.smap").string(), "--replay", (scene / "desk/video/rgb.txt").string(),
      "--camera-name", "fast",
#ifdef SEXTANT_SANITIZED
      // 5-10x slower: the same frames, every one of them, so that
      // what is asserted is the tracker's and not the build's speed.
      "--fps", "max",
#else
                                   "--fps",
                                   "30",
#endif
      "--dds-domain", std::to_string(kDomain), "--wait-for-readers", "1"};
  testing::Process daemon(args, scratch_.path() / "sextantd.log");
  ASSERT_TRUE(daemon.started());
  const std::optional<int> code = daemon.Wait(240s);
  ASSERT_TRUE(code.has_value()) << "sextantd did not finish the replay\n" << daemon.Log();
  EXPECT_EQ(*code, 0) << daemon.Log();
  WaitFor([&] { return received_.pose_count() >= truth.size(); }, 3s);

  std::lock_guard lock(received_.mutex);
  // A paced replay may drop a frame when a stage is late (newest wins): those have no pose
  // either, and count in the gaps.
  ASSERT_GE(received_.poses.size(), truth.size() * 9 / 10) << daemon.Log();
  std::vector<RunFrame> timeline;
  std::size_t tracked = 0, fast_seen = 0, fast_tracked = 0;
  for (const dds::ReceivedPose& p : received_.poses) {
    const bool posed = p.pose.state != dds::TrackingState::kLost;
    timeline.push_back({.time = p.pose.source_time_s, .posed = posed});
    tracked += posed ? 1 : 0;
    const auto index = static_cast<std::size_t>(std::lround(p.pose.source_time_s * 30));
    if (index < rate_deg_s.size() && rate_deg_s[index] > 150) {
      ++fast_seen;
      fast_tracked += posed ? 1 : 0;
    }
  }
  // From the video's first frame to its last, whether or not they were published.
  const double last_s = static_cast<double>(truth.size() - 1) / 30;
  if (timeline.front().time > 1e-3)
    timeline.insert(timeline.begin(), RunFrame{.time = 0, .posed = false});
  if (timeline.back().time < last_s - 1e-3) timeline.push_back({.time = last_s, .posed = false});
  const TrackingGap gap = LongestTrackingGap(timeline);
  const double share = static_cast<double>(tracked) / static_cast<double>(received_.poses.size());
  RecordProperty("tracked_percent", fmt::format("{:.2f}", 100 * share));
  RecordProperty("longest_gap_s", fmt::format("{:.3f}", gap.seconds));
  RecordProperty("fast_frames_tracked", fmt::format("{} of {}", fast_tracked, fast_seen));
  EXPECT_GE(share, 0.99) << tracked << " of " << received_.poses.size() << " tracked";
  EXPECT_LE(gap.seconds, 0.5) << gap.lost << " frames lost from " << gap.from << " s";
  EXPECT_GE(fast_tracked * 10, fast_seen * 9)
      << "frames turning over 150 deg/s: " << fast_tracked << " of " << fast_seen << " tracked";
}

}  // namespace
}  // namespace sextant
