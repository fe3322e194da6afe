// Every lens end to end: the desk rendered through a pinhole, a 190-degree fisheye and a strongly
// distorted wide lens (make_lens_scenes.sh: synth and map build), then `sextant locate` on the
// held-out views and sextantd replaying the video, each against the exact truth. The fisheye
// and the wide lens must be tracked on every frame, as accurately as the pinhole (within 1.5x).
// Through a Kinect-like lens (k3 1.16), a map made from the video alone, as a user makes one
// (calibrate, then map reconstruct), must track as well as the map made from known poses.
#include <gmock/gmock.h>

#include <cctype>
#include <map>

#include "daemon_fixture.h"
#include "sextant/core/intrinsics.h"
#include "sextant/evaluation/pose_list.h"
#include "sextant/evaluation/run_evaluation.h"
#include "sextant/sfm/colmap.h"
#include "sextant/testing/data.h"
#include "sextant/testing/run_command.h"
#include "sextant/testing/time_scale.h"

namespace sextant {
namespace {

struct LensFigures {
  double locate_registered = 0;  // fraction of the held-out views
  double locate_rotation_deg = 0, locate_centre_m = 0;
  double video_tracked = 0;  // fraction of the frames
  double video_rotation_deg = 0, video_centre_m = 0;
};

double Median(std::vector<double> values) {
  if (values.empty()) return std::numeric_limits<double>::infinity();
  std::sort(values.begin(), values.end());
  return values[values.size() / 2];
}

class LensesTest : public DaemonTest {
 protected:
  std::filesystem::path Lens(const std::string& name) const {
    return (testing::BinaryDir() / SEXTANT_TEST_LENSES_FROM_BINARY / name).lexically_normal();
  }

  static std::string Sextant() { return (testing::BinaryDir() / "tools/sextant").string(); }

  // `sextant locate` on the held-out views, and sextantd replaying the video (lossless, paced
  // at 30 fps), on the lens's scene and map (by default the one made from the known poses).
  LensFigures Measure(const std::string& name, int domain, std::filesystem::path map = {}) {
    const std::filesystem::path scene = Lens(name);
    if (map.empty()) map = scene / "desk.smap";
    LensFigures f;
    const std::filesystem::path poses = scratch_.path() / (name + "_query_poses.txt");
    const testing::CommandResult locate =
        testing::RunCommand(Sextant() + " locate --map " + map.string() + " --images " +
                            (scene / "desk/query/images").string() + " --out " + poses.string());
    EXPECT_EQ(locate.exit_code, 0) << locate.output;
    std::map<std::string, Rigid3> truth;
    for (const PosedCamera& c : ReadPosedCameras(scene / "desk/query/cameras_w2c.txt")) {
      truth[c.name] = c.cam_from_world;
    }
    const PoseListErrors errors = EvaluatePoseList(ReadPoseList(poses), truth, false);
    const ErrorSummary summary = SummarizeErrors(errors.errors, errors.errors.size(), truth.size());
    f.locate_registered = summary.registration_rate;
    f.locate_rotation_deg = summary.median_rotation_deg;
    f.locate_centre_m = summary.median_centre_m;

    rich_.reset();
    received_.Clear();
    map_ = map;
    Subscribe(domain, name);
    auto daemon = Start(
        WriteConfig(domain, name, false, "", ReplaySource(scene / "desk/video/rgb.txt", false)));
    const std::optional<int> code = daemon->Wait(testing::Scaled(120s));
    EXPECT_TRUE(code.has_value() && *code == 0) << daemon->Log();
    const std::vector<Rigid3> video_truth = ReadWorldFromCam(scene / "desk/video/groundtruth.txt");
    WaitFor([&] { return received_.pose_count() >= video_truth.size(); }, testing::Scaled(2s));
    std::lock_guard lock(received_.mutex);
    std::vector<double> rotation, centre;
    for (const dds::ReceivedPose& p : received_.poses) {
      if (p.pose.state == dds::TrackingState::kLost || p.pose.frame >= video_truth.size()) continue;
      const Rigid3& t = video_truth[p.pose.frame];
      rotation.push_back(p.pose.world_from_cam.rotation.angularDistance(t.rotation) * 180 / M_PI);
      centre.push_back((p.pose.world_from_cam.translation - t.translation).norm());
    }
    f.video_tracked =
        static_cast<double>(rotation.size()) / static_cast<double>(video_truth.size());
    f.video_rotation_deg = Median(rotation);
    f.video_centre_m = Median(centre);
    for (const auto& [key, value] : {std::pair{"locate_registered", f.locate_registered},
                                     {"locate_rotation_deg", f.locate_rotation_deg},
                                     {"locate_centre_mm", 1000 * f.locate_centre_m},
                                     {"video_tracked", f.video_tracked},
                                     {"video_rotation_deg", f.video_rotation_deg},
                                     {"video_centre_mm", 1000 * f.video_centre_m}}) {
      RecordProperty(name + "_" + key, std::to_string(value));
      std::printf("%s %s %.4f\n", name.c_str(), key, value);
    }
    return f;
  }

  void ExpectAsGoodAsThePinhole(const std::string& lens, int domain) {
    const LensFigures pinhole = Measure("pinhole", domain);
    ASSERT_EQ(pinhole.video_tracked, 1.0);
    const LensFigures f = Measure(lens, domain + 1);
    EXPECT_EQ(f.locate_registered, 1.0);
    EXPECT_LE(f.locate_rotation_deg, 1.5 * pinhole.locate_rotation_deg);
    EXPECT_LE(f.locate_centre_m, 1.5 * pinhole.locate_centre_m);
    EXPECT_GE(f.video_tracked, 0.99);
    EXPECT_LE(f.video_rotation_deg, 1.5 * pinhole.video_rotation_deg);
    EXPECT_LE(f.video_centre_m, 1.5 * pinhole.video_centre_m);
  }
};

TEST_F(LensesTest, A190DegreeFisheyeIsTrackedAsWellAsThePinhole) {
  ExpectAsGoodAsThePinhole("fisheye", 151);
}

TEST_F(LensesTest, AStronglyDistortedWideLensIsTrackedAsWellAsThePinhole) {
  ExpectAsGoodAsThePinhole("wide", 153);
}

// docs/your-camera.md's recipe on exact truth: the board filmed through the lens, `sextant
// calibrate`, then `map reconstruct` of every 4th frame with those intrinsics held fixed and
// aligned by --scale-from. Its k3 of 1.16 is beyond what COLMAP's mapper accepts by default.
TEST_F(LensesTest, AMapFromTheVideoAloneAfterACalibrationIsAsGoodAsTheKnownPoseMap) {
  const std::filesystem::path scene = Lens("kinect");
  const std::filesystem::path work = scratch_.path();
  const Reconstruction known = ReadColmap(scene / "desk/train/colmap/sparse_txt");
  ASSERT_EQ(known.cameras.size(), 1u);
  const std::string lens = FormatIntrinsics(known.cameras.begin()->second);
  for (const std::string& command :
       {" synth --board chessboard:9x6:0.025 --no-progress --intrinsics " + lens + " --out " +
            (work / "board").string(),
        " calibrate --board chessboard:9x6:0.025 --input " + (work / "board/images").string() +
            " --out " + (work / "calib").string()}) {
    const testing::CommandResult run = testing::RunCommand(Sextant() + command);
    ASSERT_EQ(run.exit_code, 0) << command << "\n" << run.output;
  }
  std::string calibrated = testing::ReadFile(work / "calib/intrinsics.txt");
  while (!calibrated.empty() && std::isspace(static_cast<unsigned char>(calibrated.back()))) {
    calibrated.pop_back();
  }
  const testing::CommandResult reconstruct = testing::RunCommand(
      Sextant() + " map reconstruct --every 4 --no-progress --input " +
      (scene / "desk/video/rgb.txt").string() + " --intrinsics " + calibrated + " --scale-from " +
      (scene / "desk/video/groundtruth.txt").string() + " --work " + (work / "recon").string() +
      " --map " + (work / "user.smap").string());
  ASSERT_EQ(reconstruct.exit_code, 0) << reconstruct.output;
  EXPECT_THAT(reconstruct.output, ::testing::Not(::testing::HasSubstr("focal lengths is off")));

  const LensFigures from_known_poses = Measure("kinect", 155);
  ASSERT_GE(from_known_poses.video_tracked, 0.99);
  const LensFigures from_video = Measure("kinect", 156, work / "user.smap");
  EXPECT_GE(from_video.video_tracked, 0.99);
  EXPECT_LE(from_video.video_rotation_deg, 1.5 * from_known_poses.video_rotation_deg);
  EXPECT_LE(from_video.video_centre_m, 1.5 * from_known_poses.video_centre_m);
}

}  // namespace
}  // namespace sextant
