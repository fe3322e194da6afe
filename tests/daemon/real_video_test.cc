// sextantd on real hand-held video (the shared 7-Scenes kitchen, 640x480 at 30 Hz, motion blur,
// auto-exposure): a map built with every default from the training-only model, then 150
// consecutive frames (10 to 15 s, where the old defaults lost the track for good) replayed
// losslessly, so that what is asserted is the tracker's, not the machine's speed.
#include <fmt/format.h>

#include "daemon_fixture.h"

namespace sextant {
namespace {

using namespace std::chrono_literals;

constexpr int kFirstFrame = 300;
constexpr int kFrames = 150;

TEST_F(DaemonTest, TracksRealHandHeldVideoWithTheDefaults) {
  const std::filesystem::path data = testing::DataDir();
  ASSERT_FALSE(data.empty());
  const std::filesystem::path kitchen = data / "sevenscenes_redkitchen";
  const std::filesystem::path map = scratch_.path() / "kitchen.smap";
  {
    testing::Process build({(testing::BinaryDir() / "tools/sextant").string(), "map", "build",
                            "--no-progress", "--extractor", "sextant-sift", "--sfm",
                            (kitchen / "colmap/train_split/sparse_bin").string(), "--images",
                            (kitchen / "frames").string(), "--out", map.string()},
                           scratch_.path() / "build.log");
    const std::optional<int> code = build.Wait(600s);
    ASSERT_TRUE(code.has_value() && *code == 0) << build.Log();
  }
  const std::filesystem::path list = scratch_.path() / "rgb.txt";
  {
    std::ofstream out(list);
    for (int i = kFirstFrame; i < kFirstFrame + kFrames; ++i) {
      out << fmt::format("{:.6f} {}\n", i / 30.0,
                         (kitchen / fmt::format("frames/frame-{:06d}.color.jpg", i)).string());
    }
  }
  map_ = map;
  Subscribe(147, "kitchen");
  std::ostringstream source;
  source << "source:\n  type: replay\n  replay:\n    path: " << list
         << "\n    pacing: max\n    loop: false\n";
  auto daemon = Start(WriteConfig(147, "kitchen", false, "", source.str()));
  const std::optional<int> code = daemon->Wait(240s);
  ASSERT_TRUE(code.has_value()) << "sextantd did not finish the replay\n" << daemon->Log();
  EXPECT_EQ(*code, 0) << daemon->Log();
  WaitFor([&] { return received_.pose_count() >= kFrames; }, 5s);

  const std::vector<Rigid3> truth = ReadWorldFromCam(kitchen / "groundtruth.txt");
  std::lock_guard lock(received_.mutex);
  ASSERT_EQ(received_.poses.size(), static_cast<std::size_t>(kFrames)) << daemon->Log();
  std::vector<double> centre_errors, rotation_errors;
  int lost_run = 0, longest_lost_run = 0;
  for (const dds::ReceivedPose& p : received_.poses) {
    if (p.pose.state == dds::TrackingState::kLost) {
      longest_lost_run = std::max(longest_lost_run, ++lost_run);
      continue;
    }
    lost_run = 0;
    const Rigid3& t = truth.at(static_cast<std::size_t>(kFirstFrame) + p.pose.frame);
    centre_errors.push_back((p.pose.world_from_cam.translation - t.translation).norm());
    rotation_errors.push_back(p.pose.world_from_cam.rotation.angularDistance(t.rotation) * 180 /
                              M_PI);
  }
  ASSERT_FALSE(centre_errors.empty());
  std::sort(centre_errors.begin(), centre_errors.end());
  std::sort(rotation_errors.begin(), rotation_errors.end());
  const double median_centre = centre_errors[centre_errors.size() / 2];
  const double median_rotation = rotation_errors[rotation_errors.size() / 2];
  RecordProperty("tracked", static_cast<int>(centre_errors.size()));
  RecordProperty("median_centre_mm", std::to_string(median_centre * 1000));
  RecordProperty("median_rotation_deg", std::to_string(median_rotation));
  // 99 % of the frames (issue 19); the truth (KinectFusion, colour and depth not registered)
  // has a floor of about 1-2 cm and 0.5-1 degree, and COLMAP's registration of the held-out
  // frames of this video reaches 15 mm and 0.48 degrees.
  EXPECT_GE(centre_errors.size(), static_cast<std::size_t>(kFrames * 99 / 100));
  EXPECT_LE(longest_lost_run, 15) << "frames: half a second";
  EXPECT_LT(median_centre, 0.025) << "metres";
  EXPECT_LT(median_rotation, 0.8) << "degrees";
}

}  // namespace
}  // namespace sextant
