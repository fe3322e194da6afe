#include "sextant/synth/board.h"

#include <array>
#include <cmath>
#include <numbers>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "sextant/core/error.h"
#include "sextant/core/parallel.h"
#include "sextant/synth/dataset.h"
#include "sextant/synth/random.h"
#include "sextant/synth/render.h"

namespace sextant::synth {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kBoardThickness = 0.003;
// Sheet corners this far inside the image at least, so that the detector sees the margin.
constexpr double kImageMarginPx = 4;

}  // namespace

void BoardViewsOptions::Check() const {
  if (std::string problem = camera.Validate(); !problem.empty()) {
    throw InputError("camera: " + problem);
  }
  if (sheet.empty() || (sheet.type() != CV_8UC1 && sheet.type() != CV_8UC3)) {
    throw InputError("sheet must be an 8-bit grey or BGR image");
  }
  if (!(texel > 0 && texel <= 0.01)) throw InputError("texel must be in (0, 0.01] metres");
  if (views < 1 || views > 1000) throw InputError("views must be in [1, 1000]");
  if (!(min_distance > 0.05 && min_distance <= max_distance && max_distance <= 10)) {
    throw InputError("min_distance and max_distance must satisfy 0.05 < min <= max <= 10");
  }
  RenderOptions render;
  render.supersample = supersample;
  render.Check();
  if (num_threads < 0) throw InputError("num_threads must be >= 0");
}

Scene BuildBoardScene(const cv::Mat& sheet, double texel) {
  SceneOptions desk;
  desk.num_blocks = 0;
  Scene scene = BuildScene(desk);
  const double width = sheet.cols * texel, height = sheet.rows * texel;
  Box board;
  board.centre = {0, 0, kBoardThickness / 2};
  board.half_size = {width / 2, height / 2, kBoardThickness / 2};
  board.kind = SurfaceKind::kBlock;
  scene.Add(board);
  cv::Mat bgr;
  if (sheet.channels() == 1) {
    cv::cvtColor(sheet, bgr, cv::COLOR_GRAY2BGR);
  } else {
    bgr = sheet.clone();
  }
  // Texture rows run along +y; the sheet's first row must be at +y to read unmirrored from
  // above with world +y up in the image.
  cv::Mat top;
  cv::flip(bgr, top, 0);
  for (int face = 0; face < 6; ++face) {
    Texture t;
    if (face == 4) {
      t.bgr = top;
      t.texel = texel;
    } else {  // the board's edges and underside: plain white card
      t.bgr = cv::Mat(8, 8, CV_8UC3, cv::Scalar(235, 235, 235));
      t.texel = std::max(width, height) / 8;
    }
    scene.textures.push_back(std::move(t));
  }
  return scene;
}

std::vector<Rigid3> BoardViewPoses(const BoardViewsOptions& options) {
  options.Check();
  const double half_w = options.sheet.cols * options.texel / 2;
  const double half_h = options.sheet.rows * options.texel / 2;
  const std::array<Eigen::Vector3d, 4> corners = {
      Eigen::Vector3d(-half_w, -half_h, kBoardThickness),
      {half_w, -half_h, kBoardThickness},
      {half_w, half_h, kBoardThickness},
      {-half_w, half_h, kBoardThickness}};
  const Camera& camera = options.camera;
  const CameraDomain domain = camera.Domain();
  auto sees_whole_sheet = [&](const Rigid3& cam_from_world) {
    for (const Eigen::Vector3d& corner : corners) {
      const Eigen::Vector3d p = cam_from_world * corner;
      if (p.z() < 0.05) return false;
      Eigen::Vector2d px;
      if (!camera.Project(p, domain, &px)) return false;
      if (!(px.x() >= kImageMarginPx && px.x() <= camera.width - 1 - kImageMarginPx &&
            px.y() >= kImageMarginPx && px.y() <= camera.height - 1 - kImageMarginPx)) {
        return false;
      }
    }
    return true;
  };
  Rng rng(HashMix(options.seed, 0xb0a4d));
  std::vector<Rigid3> poses;
  constexpr int kAttemptsPerView = 2000;
  for (int view = 0; view < options.views; ++view) {
    bool found = false;
    for (int attempt = 0; attempt < kAttemptsPerView && !found; ++attempt) {
      const double azimuth = rng.Uniform(0, 360) * kDeg;
      const double elevation = rng.Uniform(35, 80) * kDeg;
      const double distance = rng.Uniform(options.min_distance, options.max_distance);
      const Eigen::Vector3d target(0, 0, kBoardThickness);
      const Eigen::Vector3d centre =
          target + distance * Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth),
                                              std::cos(elevation) * std::sin(azimuth),
                                              std::sin(elevation));
      Rigid3 pose = LookAt(centre, target, rng.Uniform(-30, 30) * kDeg);
      // Turned so that the board's centre shows at a pixel drawn over the whole image: boards
      // reach the edges and corners, where the distortion is strongest.
      // y first: the order in which x86 built these views (random.h, RandomVector, says why).
      const double pixel_y = rng.Uniform(0.05, 0.95) * camera.height;
      const Eigen::Vector2d pixel(rng.Uniform(0.05, 0.95) * camera.width, pixel_y);
      const Eigen::Quaterniond turn = Eigen::Quaterniond::FromTwoVectors(
          Eigen::Vector3d::UnitZ(), camera.CamRayFromImage(pixel));
      pose.rotation = (turn * pose.rotation).normalized();
      pose.translation = turn * pose.translation;
      if (sees_whole_sheet(pose)) {
        poses.push_back(pose);
        found = true;
      }
    }
    if (!found) {
      throw InputError("the camera cannot see the whole sheet from min_distance..max_distance");
    }
  }
  return poses;
}

std::vector<cv::Mat> RenderBoardViews(const BoardViewsOptions& options,
                                      std::vector<Rigid3>* poses) {
  const std::vector<Rigid3> view_poses = BoardViewPoses(options);
  const Scene scene = BuildBoardScene(options.sheet, options.texel);
  std::vector<cv::Mat> images(view_poses.size());
  RenderOptions render;
  render.supersample = options.supersample;
  ParallelOptions parallel;
  parallel.num_threads = options.num_threads;
  parallel.label = "rendering board views";
  parallel.show_progress = options.show_progress;
  ParallelFor(
      view_poses.size(),
      [&](std::size_t i) {
        images[i] = RenderImage(scene, options.camera, std::span(&view_poses[i], 1), render);
      },
      parallel);
  if (poses != nullptr) *poses = view_poses;
  return images;
}

}  // namespace sextant::synth
