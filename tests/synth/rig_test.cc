// `sextant synth --rig`: the rig specs, the closed room, and a rig capture whose files agree
// with each other and with the body's path (a camera's truth is the body's composed with its
// mounting); the capture without a rig is the one it always was.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <numbers>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "sextant/core/error.h"
#include "sextant/core/intrinsics.h"
#include "sextant/evaluation/run_evaluation.h"
#include "sextant/evaluation/tum_trajectory.h"
#include "sextant/synth/dataset.h"
#include "sextant/synth/rig.h"
#include "sextant/testing/data.h"

namespace sextant::synth {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// The camera's optical axis in the body.
Eigen::Vector3d Axis(const RigCamera& c) {
  return c.base_from_cam.rotation * Eigen::Vector3d::UnitZ();
}

TEST(Rig, MountingFollowsTheBodyAndOpticalConventions) {
  // Forward: optical z along body x, image right along body -y, image down along body -z.
  const Rigid3 forward = MountCamera({0.1, 0.2, 0.3}, 0, 0, 0);
  EXPECT_LT((forward.rotation * Eigen::Vector3d::UnitZ() - Eigen::Vector3d::UnitX()).norm(), 1e-12);
  EXPECT_LT((forward.rotation * Eigen::Vector3d::UnitX() + Eigen::Vector3d::UnitY()).norm(), 1e-12);
  EXPECT_LT((forward.rotation * Eigen::Vector3d::UnitY() + Eigen::Vector3d::UnitZ()).norm(), 1e-12);
  EXPECT_EQ(forward.translation, Eigen::Vector3d(0.1, 0.2, 0.3));
  // Yaw turns left, pitch looks down.
  const Eigen::Vector3d left =
      MountCamera({0, 0, 0}, 90 * kDeg, 0, 0).rotation * Eigen::Vector3d::UnitZ();
  EXPECT_LT((left - Eigen::Vector3d::UnitY()).norm(), 1e-12);
  const Eigen::Vector3d down =
      MountCamera({0, 0, 0}, 0, 30 * kDeg, 0).rotation * Eigen::Vector3d::UnitZ();
  EXPECT_NEAR(down.z(), -0.5, 1e-12);
}

TEST(Rig, BuiltInsAreTheGeometriesTheyName) {
  const std::vector<RigCamera> tri = ParseRig("tri");
  ASSERT_EQ(tri.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    const Eigen::Vector3d a = Axis(tri[i]), b = Axis(tri[(i + 1) % 3]);
    const double yaw_step =
        std::atan2(a.x() * b.y() - a.y() * b.x(), a.x() * b.x() + a.y() * b.y());
    EXPECT_NEAR(std::abs(yaw_step), 120 * kDeg, 1e-12) << tri[i].name;
    EXPECT_NEAR(a.z(), -std::sin(35 * kDeg), 1e-12);
    EXPECT_NEAR(tri[i].base_from_cam.translation.norm(), 0.05, 1e-12);
  }
  const std::vector<RigCamera> stereo = ParseRig("stereo");
  ASSERT_EQ(stereo.size(), 2u);
  EXPECT_NEAR((stereo[0].base_from_cam.translation - stereo[1].base_from_cam.translation).norm(),
              0.12, 1e-12);
  EXPECT_LT(stereo[0].base_from_cam.rotation.angularDistance(stereo[1].base_from_cam.rotation),
            1e-9);
  // The list form gives the same cameras.
  const std::vector<RigCamera> listed = ParseRig(" left:0,0.06,0,0,45 ; right:0,-0.06,0,0,45,0 ");
  ASSERT_EQ(listed.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(listed[i].name, stereo[i].name);
    EXPECT_LT((listed[i].base_from_cam.translation - stereo[i].base_from_cam.translation).norm(),
              1e-15);
    EXPECT_LT(listed[i].base_from_cam.rotation.angularDistance(stereo[i].base_from_cam.rotation),
              1e-9);
  }
  for (const char* bad : {"", "quad", "a:1,2,3,4", "a:1,2,3,4,5,6,7", "a:1,2,x,4,5"}) {
    EXPECT_THROW(ParseRig(bad), InputError) << bad;
  }
}

TEST(Rig, OptionsNameTheBadField) {
  RigOptions o;
  o.cameras = ParseRig("tri");
  o.Check();
  o.offset_s["back"] = 0.5;
  EXPECT_THROW(o.Check(), InputError);
  o.offset_s = {{"left", 0.5}};
  o.cover_from_s = {{"nobody", 0}};
  EXPECT_THROW(o.Check(), InputError);
  o.cover_from_s.clear();
  o.cameras[1].name = "front";
  EXPECT_THROW(o.Check(), InputError);
  o.cameras[1].name = "front/left";
  EXPECT_THROW(o.Check(), InputError);
}

// The room is the walls' scene, box for box and texel for texel, with two walls more.
TEST(Rig, TheRoomAddsTwoWallsToTheWallsScene) {
  SceneOptions options;
  options.block_texel = 0.003;
  options.walls = true;
  const Scene walls = BuildScene(options);
  options.room = true;
  const Scene room = BuildScene(options);
  ASSERT_EQ(room.boxes.size(), walls.boxes.size() + 2);
  for (std::size_t i = 0; i < walls.boxes.size(); ++i) {
    EXPECT_EQ(room.boxes[i].centre, walls.boxes[i].centre) << i;
    EXPECT_EQ(room.boxes[i].half_size, walls.boxes[i].half_size) << i;
  }
  for (std::size_t i = 0; i < walls.textures.size(); ++i) {
    ASSERT_EQ(cv::norm(room.textures[i].bgr, walls.textures[i].bgr, cv::NORM_INF), 0) << i;
  }
  for (std::size_t i = walls.boxes.size(); i < room.boxes.size(); ++i) {
    EXPECT_EQ(room.boxes[i].kind, SurfaceKind::kWall);
  }
  // From the table's centre, every horizontal direction meets a wall.
  for (int a = 0; a < 360; a += 15) {
    Hit hit;
    const Eigen::Vector3d d(std::cos(a * kDeg), std::sin(a * kDeg), 0);
    ASSERT_TRUE(room.Intersect({0, 0, 0.5}, d, &hit)) << a;
    EXPECT_EQ(room.boxes[static_cast<std::size_t>(hit.box)].kind, SurfaceKind::kWall) << a;
  }
}

// FNV-1a over a capture: every text file as it is, every PNG as its decoded pixels (the PNG
// encoder's bytes may differ between library versions; the pixels may not).
std::uint64_t CaptureHash(const std::filesystem::path& dir) {
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir)) {
    if (e.is_regular_file()) files.push_back(std::filesystem::relative(e.path(), dir));
  }
  std::sort(files.begin(), files.end());
  std::uint64_t h = 0xcbf29ce484222325ULL;
  auto add = [&](const void* data, std::size_t size) {
    for (std::size_t i = 0; i < size; ++i) {
      h = (h ^ static_cast<const unsigned char*>(data)[i]) * 0x100000001b3ULL;
    }
  };
  for (const std::filesystem::path& f : files) {
    const std::string name = f.generic_string();
    add(name.data(), name.size());
    if (f.extension() == ".png") {
      const cv::Mat image = cv::imread((dir / f).string(), cv::IMREAD_UNCHANGED);
      add(image.data, image.total() * image.elemSize());
    } else {
      const std::string bytes = testing::ReadFile(dir / f);
      add(bytes.data(), bytes.size());
    }
  }
  return h;
}

// The capture without a rig (and with the walls) as it was before rigs: its hash was taken with
// the build before them (8d4ddc8), as `sextant synth --out D --width 64 --height 48
// --train-views 3 --query-views 1 --video-seconds 1 --fps 3 --supersample 1 --walls
// --motion-blur --noise 2`.
TEST(RigCapture, WithoutARigTheCaptureIsUnchanged) {
  testing::ScratchDir dir;
  CaptureOptions o;
  o.scene.walls = true;
  o.camera = DefaultCamera(64, 48);
  o.train_views = 3;
  o.query_views = 1;
  o.video_seconds = 1;
  o.fps = 3;
  o.supersample = 1;
  o.motion_blur = true;
  o.noise_sigma = 2;
  o.show_progress = false;
  o.sparse.show_progress = false;
  WriteCapture(o, dir.path());
  EXPECT_FALSE(std::filesystem::exists(dir / "rig"));
  EXPECT_EQ(CaptureHash(dir.path()), 0xe833b40b757c7404ULL);
}

// One small tri capture, one camera out of sync and one covered halfway.
class TriCapture : public ::testing::Test {
 protected:
  static constexpr int kFps = 4;
  static constexpr double kOffset = 0.3;     // left
  static constexpr double kCoverFrom = 0.5;  // right
  static void SetUpTestSuite() {
    dir_ = new testing::ScratchDir;
    CaptureOptions o;
    o.scene.block_texel = 0.003;
    o.scene.room = true;
    o.camera = DefaultCamera(96, 72);
    o.train_views = 2;
    o.query_views = 0;
    o.video_seconds = 1;
    o.fps = kFps;
    o.supersample = 1;
    o.cloud_spacing = 0.02;
    o.rig.cameras = ParseRig("tri");
    o.rig.train_sets = 2;
    o.rig.offset_s["left"] = kOffset;
    o.rig.cover_from_s["right"] = kCoverFrom;
    o.show_progress = false;
    o.sparse.show_progress = false;
    options_ = o;
    WriteCapture(o, dir_->path());
  }
  static void TearDownTestSuite() { delete dir_; }
  static std::filesystem::path Rig() { return dir_->path() / "rig"; }
  static inline testing::ScratchDir* dir_ = nullptr;
  static inline CaptureOptions options_;
};

TEST_F(TriCapture, RigYamlIsACamerasListOfTheRig) {
  const YAML::Node yaml = YAML::LoadFile((Rig() / "rig.yaml").string());
  ASSERT_EQ(yaml.size(), 1u);  // nothing but the list: it pastes into a config as it is
  const YAML::Node cameras = yaml["cameras"];
  ASSERT_TRUE(cameras.IsSequence());
  ASSERT_EQ(cameras.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    const YAML::Node c = cameras[i];
    const RigCamera& truth = options_.rig.cameras[i];
    EXPECT_EQ(c["name"].as<std::string>(), truth.name);
    EXPECT_EQ(c["source"]["type"].as<std::string>(), "replay");
    EXPECT_TRUE(std::filesystem::exists(Rig() / c["source"]["replay"]["path"].as<std::string>()));
    const Camera camera = ParseIntrinsics(c["intrinsics"].as<std::string>());
    EXPECT_EQ(camera.fx, options_.camera.fx);
    EXPECT_EQ(camera.cx, options_.camera.cx);
    EXPECT_EQ(camera.cy, options_.camera.cy);
    const YAML::Node m = c["camera_in_base"];
    ASSERT_EQ(m.size(), 7u);
    const Eigen::Vector3d t(m["x"].as<double>(), m["y"].as<double>(), m["z"].as<double>());
    const Eigen::Quaterniond q(m["qw"].as<double>(), m["qx"].as<double>(), m["qy"].as<double>(),
                               m["qz"].as<double>());
    EXPECT_LT((t - truth.base_from_cam.translation).norm(), 1e-11);
    EXPECT_LT((q.coeffs() - truth.base_from_cam.rotation.coeffs()).norm(), 1e-11);
  }
}

// The largest difference of two unit quaternions up to sign.
double QuaternionGap(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return std::min((a.coeffs() - b.coeffs()).cwiseAbs().maxCoeff(),
                  (a.coeffs() + b.coeffs()).cwiseAbs().maxCoeff());
}

TEST_F(TriCapture, EachCameraIsTheBodyComposedWithItsMounting) {
  const RigTrajectory body(options_.scene.seed, options_.video_seconds);
  const std::vector<TimedPose> body_truth = ReadTumTrajectory(Rig() / "body_groundtruth.txt");
  ASSERT_EQ(body_truth.size(), 4u);
  for (std::size_t i = 0; i < body_truth.size(); ++i) {
    const double t = static_cast<double>(i) / kFps;
    EXPECT_NEAR(body_truth[i].timestamp, t, 1e-9);
    const Rigid3 file = body_truth[i].cam_from_world.Inverse();
    EXPECT_LT((file.translation - body.WorldFromBody(t).translation).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LT(QuaternionGap(file.rotation, body.WorldFromBody(t).rotation), 1e-9);
  }
  for (const RigCamera& c : options_.rig.cameras) {
    const double offset = c.name == "left" ? kOffset : 0;
    const std::vector<TimedPose> truth = ReadTumTrajectory(Rig() / c.name / "groundtruth.txt");
    const std::vector<FrameEntry> frames = ReadFrameList(Rig() / c.name / "rgb.txt");
    const std::vector<PosedCamera> listed = ReadPosedCameras(Rig() / c.name / "cameras_w2c.txt");
    ASSERT_EQ(truth.size(), body_truth.size()) << c.name;
    ASSERT_EQ(frames.size(), body_truth.size()) << c.name;
    ASSERT_EQ(listed.size(), body_truth.size()) << c.name;
    for (std::size_t i = 0; i < truth.size(); ++i) {
      // The offset camera is stamped, and was, at t + offset.
      const double t = static_cast<double>(i) / kFps + offset;
      EXPECT_NEAR(frames[i].time, t, 1e-9) << c.name;
      EXPECT_NEAR(truth[i].timestamp, t, 1e-9) << c.name;
      EXPECT_TRUE(std::filesystem::exists(Rig() / c.name / "frames" / frames[i].name));
      const Rigid3 expected = body.WorldFromBody(t) * c.base_from_cam;
      const Rigid3 file = truth[i].cam_from_world.Inverse();
      EXPECT_LT((file.translation - expected.translation).cwiseAbs().maxCoeff(), 1e-9) << c.name;
      EXPECT_LT(QuaternionGap(file.rotation, expected.rotation), 1e-9) << c.name;
      EXPECT_LT((listed[i].cam_from_world.Centre() - expected.translation).norm(), 1e-6);
    }
  }
}

TEST_F(TriCapture, TheCoveredCameraIsBlackFromItsTimeOnAndOnlyThen) {
  for (const RigCamera& c : options_.rig.cameras) {
    const std::vector<FrameEntry> frames = ReadFrameList(Rig() / c.name / "rgb.txt");
    for (const FrameEntry& f : frames) {
      const cv::Mat image = cv::imread((Rig() / c.name / "frames" / f.name).string());
      ASSERT_FALSE(image.empty());
      const bool black = cv::countNonZero(image.reshape(1)) == 0;
      EXPECT_EQ(black, c.name == "right" && f.time >= kCoverFrom) << c.name << " " << f.time;
    }
  }
}

TEST_F(TriCapture, TrainingHasEveryCameraFromEveryBodyAndNoVideo) {
  EXPECT_FALSE(std::filesystem::exists(dir_->path() / "video"));
  const std::vector<PosedCamera> listed =
      ReadPosedCameras(dir_->path() / "train" / "cameras_w2c.txt");
  ASSERT_EQ(listed.size(), 2u + 2 * 3);
  const std::vector<Rigid3> bodies = RigTrainingBodies(2, options_.scene.seed);
  for (std::size_t b = 0; b < 2; ++b) {
    for (std::size_t k = 0; k < 3; ++k) {
      const PosedCamera& p = listed[2 + 3 * b + k];
      const RigCamera& c = options_.rig.cameras[k];
      EXPECT_NE(p.name.find(c.name), std::string::npos) << p.name;
      EXPECT_TRUE(std::filesystem::exists(dir_->path() / "train" / "images" / p.name));
      EXPECT_LT((p.cam_from_world.Centre() - (bodies[b] * c.base_from_cam).translation).norm(),
                1e-6);
    }
  }
  // The bodies go all the way round the table.
  double max_gap = 0;
  const std::vector<Rigid3> ring = RigTrainingBodies(16, 1);
  for (std::size_t i = 0; i < ring.size(); ++i) {
    const Eigen::Vector3d a = ring[i].translation, b = ring[(i + 1) % ring.size()].translation;
    max_gap = std::max(max_gap,
                       std::abs(std::remainder(std::atan2(b.y(), b.x()) - std::atan2(a.y(), a.x()),
                                               2 * std::numbers::pi)));
  }
  EXPECT_LT(max_gap, 2 * std::numbers::pi / 16 * 1.5);
}

}  // namespace
}  // namespace sextant::synth
