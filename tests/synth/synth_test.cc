// The built-in desk scene: determinism, exact geometry, the pixel convention shared by renderer
// and projection, and that what it writes reads back and makes a map.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

#include "sextant/core/error.h"
#include "sextant/core/pixel_convention.h"
#include "sextant/evaluation/pose_list.h"
#include "sextant/map_builder/builder.h"
#include "sextant/sfm/colmap.h"
#include "sextant/sfm/ply.h"
#include "sextant/synth/dataset.h"
#include "sextant/synth/random.h"
#include "sextant/testing/data.h"

namespace sextant::synth {
namespace {

// Coarse textures keep scene building quick in Debug and sanitizer builds; the geometry is the
// default scene's (textures draw from their own random stream).
SceneOptions QuickScene() {
  SceneOptions s;
  s.block_texel = 0.003;
  return s;
}

const Scene& DefaultGeometry() {
  static const Scene scene = BuildScene(QuickScene());
  return scene;
}

// A small capture, quick enough for the suite.
CaptureOptions SmallCapture(int width, int height) {
  CaptureOptions o;
  o.scene = QuickScene();
  o.camera = DefaultCamera(width, height);
  o.train_views = 4;
  o.query_views = 1;
  o.video_seconds = 1;
  o.fps = 4;
  o.supersample = 2;
  o.cloud_spacing = 0.01;
  o.show_progress = false;
  o.sparse.show_progress = false;
  return o;
}

TEST(Rng, IsFixedByTheSeedAndInRange) {
  Rng a(42), b(42), c(43);
  bool differs = false;
  for (int i = 0; i < 1000; ++i) {
    const std::uint64_t x = a.Next();
    ASSERT_EQ(x, b.Next());
    differs |= x != c.Next();
  }
  for (int i = 0; i < 1000; ++i) {
    const double u = a.Uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    const int k = a.Int(-3, 5);
    ASSERT_GE(k, -3);
    ASSERT_LE(k, 5);
  }
  EXPECT_TRUE(differs);
  // The first output of SplitMix64 from 0 (a published test vector) pins the generator.
  EXPECT_EQ(Rng(0).Next(), 0xe220a8397b1dcdafULL);
}

TEST(Options, NameTheBadField) {
  CaptureOptions o;
  o.supersample = 0;
  try {
    o.Check();
    FAIL() << "accepted supersample 0";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("supersample"), std::string::npos) << e.what();
  }
  o = {};
  o.train_views = 1;
  EXPECT_THROW(o.Check(), InputError);
  o = {};
  o.camera.fx = -1;
  EXPECT_THROW(o.Check(), InputError);
  o = {};
  o.turn_speed = 0;
  EXPECT_THROW(o.Check(), InputError);
  SceneOptions s;
  s.num_blocks = -1;
  EXPECT_THROW(s.Check(), InputError);
}

TEST(Scene, HasTheTableAndBlocksOnIt) {
  const Scene& scene = DefaultGeometry();
  ASSERT_GE(scene.table, 0);
  int blocks = 0, stacked = 0;
  for (const Box& b : scene.boxes) {
    if (b.kind != SurfaceKind::kBlock) continue;
    ++blocks;
    const double bottom = b.centre.z() - b.half_size.z();
    EXPECT_GE(bottom, -1e-12);  // nothing sinks into the table
    if (bottom > 1e-9) ++stacked;
  }
  EXPECT_GE(blocks, 30);
  EXPECT_GE(stacked, 4);
  EXPECT_EQ(scene.textures.size(), 6 * scene.boxes.size());
}

// The depth the renderer reports for a pixel is the depth of the plane it shows, computed
// independently from the intrinsics and the pose.
TEST(Render, DepthAgreesWithThePlanesOfTheScene) {
  const Scene& scene = DefaultGeometry();
  const Camera camera = DefaultCamera(160, 120);
  for (const Rigid3& pose : TrainingPoses(3, 1)) {
    const GeometryImage g = RenderGeometry(scene, camera, pose);
    const Eigen::Matrix3d world_from_cam = pose.rotation.conjugate().toRotationMatrix();
    const Eigen::Vector3d centre = pose.Centre();
    int table_pixels = 0, top_pixels = 0;
    for (int y = 0; y < g.height; ++y) {
      for (int x = 0; x < g.width; ++x) {
        const int surface = g.surface[g.Index(x, y)];
        if (surface < 0 || surface % 6 != 4) continue;  // upward faces only: z = const planes
        const Box& box = scene.boxes[static_cast<std::size_t>(surface / 6)];
        const double plane_z = box.centre.z() + box.half_size.z();
        const Eigen::Vector3d d =
            world_from_cam *
            Eigen::Vector3d((x - camera.cx) / camera.fx, (y - camera.cy) / camera.fy, 1.0);
        const double depth = (plane_z - centre.z()) / d.z();  // camera z, since d_cam.z = 1
        ASSERT_NEAR(g.depth[g.Index(x, y)], depth, 1e-9) << x << "," << y;
        ASSERT_NEAR(g.points[g.Index(x, y)].z(), plane_z, 1e-9);
        if (surface / 6 == scene.table) {
          ASSERT_NEAR(plane_z, 0.0, 1e-12);
          ++table_pixels;
        } else {
          ++top_pixels;
        }
      }
    }
    EXPECT_GT(table_pixels, 1000);
    EXPECT_GT(top_pixels, 200);
  }
}

// The hit point of the ray through a pixel centre projects back to that pixel centre.
TEST(Render, HitPointsReprojectToTheirPixel) {
  const Scene& scene = DefaultGeometry();
  for (double k1 : {0.0, -0.25}) {
    Camera camera = DefaultCamera(640, 480);
    camera.k1 = k1;
    camera.k2 = k1 != 0 ? 0.06 : 0.0;
    camera.model = camera.HasDistortion() ? CameraModel::kOpenCV : CameraModel::kPinhole;
    const Rigid3 pose = TrainingPoses(2, 3)[1];
    int checked = 0;
    for (int y = 0; y < camera.height; y += 37) {
      for (int x = 0; x < camera.width; x += 29) {
        Hit hit;
        if (!CastPixelRay(scene, camera, pose, Eigen::Vector2d(x, y), &hit)) continue;  // sky
        const Eigen::Vector2d uv = camera.ImageFromCam(pose * hit.point);
        ASSERT_LT((uv - Eigen::Vector2d(x, y)).norm(), 1e-6) << x << "," << y << " k1 " << k1;
        ++checked;
      }
    }
    EXPECT_GT(checked, 200);
  }
}

// A uniform texture for hand-made scenes.
void AddPlain(Scene* scene, const Box& box, double grey) {
  scene->Add(box);
  for (int f = 0; f < 6; ++f) {
    scene->textures.push_back({cv::Mat(8, 8, CV_8UC3, cv::Scalar::all(255 * grey)), 1.0});
  }
}

// Pins renderer and projection together through the pixels themselves: a tiny white square on
// a black plane renders with its intensity centroid where ImageFromCam projects its centre.
TEST(Render, AMarkerAppearsWhereItProjects) {
  for (double k1 : {0.0, -0.4}) {
    // A small, narrow camera keeps the test quick while a marker spans a few pixels.
    Camera camera = DefaultCamera(128, 96);
    camera.fx = camera.fy = 200;
    camera.k1 = k1;
    camera.model = camera.HasDistortion() ? CameraModel::kOpenCV : CameraModel::kPinhole;
    const Rigid3 pose = LookAt({0.2, -0.3, 0.35}, {0, 0, 0}, 0.2);
    // Markers far off the optical axis and off the pixel grid, so that distortion and the
    // half-pixel convention both move them by more than the tolerance.
    Scene scene;
    AddPlain(&scene, {{0, 0, -0.5}, {10, 10, 0.5}, 0, SurfaceKind::kTable}, 0.0);
    std::vector<Eigen::Vector3d> markers;
    for (const Eigen::Vector2d& where :
         {Eigen::Vector2d(104.3, 21.6), Eigen::Vector2d(17.8, 80.2), Eigen::Vector2d(63.5, 47.5)}) {
      Hit on_plane;
      ASSERT_TRUE(CastPixelRay(scene, camera, pose, where, &on_plane));
      markers.push_back(on_plane.point + Eigen::Vector3d(0, 0, 0.0002));
    }
    for (const Eigen::Vector3d& marker : markers) {
      AddPlain(&scene,
               {marker - Eigen::Vector3d(0, 0, 0.0001),
                {0.003, 0.003, 0.0001},
                0.3,
                SurfaceKind::kBlock},
               1.0);
    }
    scene.ambient = 1.0;
    scene.diffuse = 0.0;
    RenderOptions options;
    options.supersample = 5;
    const cv::Mat image = RenderImage(scene, camera, std::span(&pose, 1), options);
    for (std::size_t m = 0; m < markers.size(); ++m) {
      const Eigen::Vector2d expected = camera.ImageFromCam(pose * markers[m]);
      Camera pinhole = camera;
      pinhole.k1 = 0;
      if (k1 != 0 && m < 2) {
        EXPECT_GT((pinhole.ImageFromCam(pose * markers[m]) - expected).norm(), 1.0);
      }
      double sum = 0, sx = 0, sy = 0;
      const int x0 = static_cast<int>(expected.x()), y0 = static_cast<int>(expected.y());
      for (int y = y0 - 7; y <= y0 + 7; ++y) {
        for (int x = x0 - 7; x <= x0 + 7; ++x) {
          const double v = image.at<cv::Vec3b>(y, x)[1];
          sum += v;
          sx += v * x;
          sy += v * y;
        }
      }
      ASSERT_GT(sum, 2 * 255.0);  // a few pixels of white
      const Eigen::Vector2d centroid(sx / sum, sy / sum);
      EXPECT_LT((centroid - expected).norm(), 0.1)
          << "k1 " << k1 << ": centroid " << centroid.transpose() << " projection "
          << expected.transpose();
    }
  }
}

TEST(Trajectory, IsSmoothWithOccasionalFastTurns) {
  const HandheldTrajectory trajectory(1, 10);
  double max_step_deg = 0;
  int slow = 0;
  const int frames = 300;
  for (int i = 1; i < frames; ++i) {
    const Rigid3 a = trajectory.At((i - 1) / 30.0), b = trajectory.At(i / 30.0);
    EXPECT_LT((a.Centre() - b.Centre()).norm(), 0.02) << i;  // under 0.6 m/s
    const double deg = a.rotation.angularDistance(b.rotation) * 180 / std::numbers::pi;
    max_step_deg = std::max(max_step_deg, deg);
    slow += deg < 1.0;
  }
  EXPECT_GT(max_step_deg, 3.0);  // a fast turn: over 90 degrees per second
  EXPECT_GT(slow, frames * 3 / 4);
}

// The peak angular rate of the walk, sampled at 1 kHz (degrees per second).
double PeakTurnRate(const HandheldTrajectory& trajectory, double seconds) {
  double peak = 0;
  for (double t = 0.001; t < seconds; t += 0.001) {
    const Rigid3 a = trajectory.At(t - 0.001), b = trajectory.At(t);
    peak = std::max(peak, a.rotation.angularDistance(b.rotation) * 180 / std::numbers::pi / 0.001);
  }
  return peak;
}

TEST(Trajectory, TurnSpeedMakesTheSameTurnsFaster) {
  const double normal = PeakTurnRate(HandheldTrajectory(1, 20), 20);
  const double fast = PeakTurnRate(HandheldTrajectory(1, 20, 2), 20);
  EXPECT_GT(normal, 150);
  EXPECT_LT(normal, 320);
  // The drift and the shake stay as they were: the turns alone are twice as fast.
  EXPECT_NEAR(fast / normal, 2, 0.25);
}

TEST(Capture, SameOptionsSameBytesAnotherSeedAnotherScene) {
  testing::ScratchDir a, b, c;
  CaptureOptions o = SmallCapture(160, 120);
  o.motion_blur = true;
  o.noise_sigma = 2;
  WriteCapture(o, a.path());
  WriteCapture(o, b.path());
  std::size_t files = 0;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(a.path())) {
    if (!entry.is_regular_file()) continue;
    const auto relative = std::filesystem::relative(entry.path(), a.path());
    ASSERT_TRUE(std::filesystem::exists(b.path() / relative)) << relative;
    ASSERT_EQ(testing::ReadFile(entry.path()), testing::ReadFile(b.path() / relative)) << relative;
    ++files;
  }
  // train: 4 images, list, 3 model files, cloud; query: image, list; video: 4 frames, 3 lists.
  EXPECT_EQ(files, 4u + 1 + 3 + 1 + 1 + 1 + 4 + 3);
  o.scene.seed = 2;
  WriteCapture(o, c.path());
  for (const char* file :
       {"train/images/train_000.png", "train/cloud.ply", "video/frames/000002.png"}) {
    EXPECT_NE(testing::ReadFile(a / file), testing::ReadFile(c / file)) << file;
  }
}

TEST(Capture, RefusesANonEmptyFolderUnlessForced) {
  testing::ScratchDir dir;
  std::ofstream(dir / "keep.txt") << "x";
  CaptureOptions o = SmallCapture(96, 72);
  o.video_seconds = 0;
  o.query_views = 0;
  try {
    WriteCapture(o, dir.path());
    FAIL() << "wrote into a non-empty folder";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("force"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "train"));
  o.force = true;
  WriteCapture(o, dir.path());
  EXPECT_TRUE(std::filesystem::exists(dir / "train" / "cameras_w2c.txt"));
  EXPECT_TRUE(std::filesystem::exists(dir / "keep.txt"));  // only train/, query/, video/ go
}

// One capture shared by the tests that read it back.
class DeskCapture : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::ScratchDir;
    CaptureOptions o = SmallCapture(320, 240);
    o.scene.block_texel = 0.0015;  // a pixel is about 3 mm at 0.9 m
    o.train_views = 8;
    o.query_views = 2;
    o.fps = 5;
    summary_ = WriteCapture(o, dir_->path());
  }
  static void TearDownTestSuite() { delete dir_; }
  static inline testing::ScratchDir* dir_ = nullptr;
  static inline CaptureSummary summary_;
};

TEST_F(DeskCapture, TheModelReadsBackAndItsTracksAreExact) {
  const Reconstruction rec = ReadColmap(dir_->path() / "train" / "colmap");
  ASSERT_EQ(rec.images.size(), 8u);
  ASSERT_EQ(rec.points.size(), summary_.points3d);
  EXPECT_GT(rec.points.size(), 100u);
  const std::vector<PosedCamera> listed =
      ReadPosedCameras(dir_->path() / "train" / "cameras_w2c.txt");
  ASSERT_EQ(listed.size(), 8u);
  for (const PosedCamera& p : listed) {
    const Image* image = rec.FindImageByName(p.name);
    ASSERT_NE(image, nullptr) << p.name;
    EXPECT_LT((image->cam_from_world.Centre() - p.cam_from_world.Centre()).norm(), 1e-9);
    EXPECT_TRUE(std::filesystem::exists(dir_->path() / "train" / "images" / p.name));
  }
  for (const Point3D& point : rec.points) {
    ASSERT_GE(point.track.size(), 2u);
    for (const TrackElement& e : point.track) {
      const Image& image = rec.images.at(e.image_id);
      const Camera& camera = rec.cameras.at(image.camera_id);
      const Eigen::Vector2d uv = camera.ImageFromCam(image.cam_from_world * point.xyz);
      ASSERT_LT((uv - image.points2d[e.point2d_idx].xy).norm(), 1.0 + 1e-6);
    }
  }
  const PointCloud cloud = ReadPly(dir_->path() / "train" / "cloud.ply");
  EXPECT_GT(cloud.positions.size(), 5000u);
  EXPECT_EQ(cloud.normals.size(), cloud.positions.size());
  EXPECT_EQ(cloud.colors.size(), cloud.positions.size());
}

TEST_F(DeskCapture, AMapBuildsFromIt) {
  const Reconstruction rec = ReadColmap(dir_->path() / "train" / "colmap");
  MapBuilderOptions options;
  options.show_progress = false;
  const MapBuildResult result =
      BuildKeypointMap(rec, dir_->path() / "train" / "images", options, {});
  EXPECT_GT(result.map.size(), 50u) << "of " << rec.points.size() << " points";
}

TEST_F(DeskCapture, TumFilesParseAndGroundTruthInvertsTheCameraList) {
  const std::filesystem::path video = dir_->path() / "video";
  const std::vector<PosedCamera> cameras = ReadPosedCameras(video / "cameras_w2c.txt");
  ASSERT_EQ(cameras.size(), 5u);
  std::ifstream rgb(video / "rgb.txt"), truth(video / "groundtruth.txt");
  std::string line;
  std::vector<double> stamps;
  while (std::getline(rgb, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    double t;
    std::string path;
    ASSERT_TRUE(s >> t >> path) << line;
    EXPECT_TRUE(std::filesystem::exists(video / path)) << path;
    EXPECT_EQ(std::filesystem::path(path).filename(), cameras[stamps.size()].name);
    stamps.push_back(t);
  }
  ASSERT_EQ(stamps.size(), 5u);
  std::size_t i = 0;
  while (std::getline(truth, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    double t, tx, ty, tz, qx, qy, qz, qw;
    ASSERT_TRUE(s >> t >> tx >> ty >> tz >> qx >> qy >> qz >> qw) << line;
    ASSERT_LT(i, cameras.size());
    EXPECT_NEAR(t, stamps[i], 1e-9);
    EXPECT_NEAR(t, static_cast<double>(i) / 5.0, 1e-6);
    const Rigid3& w2c = cameras[i].cam_from_world;
    EXPECT_LT((Eigen::Vector3d(tx, ty, tz) - w2c.Centre()).norm(), 1e-7);
    const Eigen::Quaterniond q(qw, qx, qy, qz);
    EXPECT_LT(q.angularDistance(w2c.rotation.conjugate()), 1e-7);
    ++i;
  }
  EXPECT_EQ(i, 5u);
}

}  // namespace
}  // namespace sextant::synth
