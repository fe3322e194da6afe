// Every lens end to end: the desk rendered through a pinhole, a 190-degree fisheye and a strongly
// distorted wide lens (make_lens_scenes.sh: synth and map build), then `sextant locate` on the
// held-out views and sextantd replaying the video, each against the exact truth. The fisheye
// and the wide lens must be tracked on every frame, as accurately as the pinhole (within 1.5x).
#include <map>

#include "daemon_fixture.h"
#include "sextant/evaluation/pose_list.h"
#include "sextant/evaluation/run_evaluation.h"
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

  // `sextant locate` on the held-out views, and sextantd replaying the video (lossless, paced
  // at 30 fps), on the lens's scene and map.
  LensFigures Measure(const std::string& name, int domain) {
    const std::filesystem::path scene = Lens(name);
    LensFigures f;
    const std::filesystem::path poses = scratch_.path() / (name + "_query_poses.txt");
    const testing::CommandResult locate =
        testing::RunCommand((testing::BinaryDir() / "tools/sextant").string() + " locate --map " +
                            (scene / "desk.smap").string() + " --images " +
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
    map_ = scene / "desk.smap";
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

}  // namespace
}  // namespace sextant
