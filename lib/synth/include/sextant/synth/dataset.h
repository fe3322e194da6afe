// `sextant synth`: a complete synthetic capture of the desk scene with exact ground truth.
//
// Writes, under one folder:
//   train/images/*.png, train/cameras_w2c.txt, train/colmap/sparse_txt/, train/cloud.ply
//   query/images/*.png, query/cameras_w2c.txt
//   video/frames/*.png, video/rgb.txt, video/groundtruth.txt, video/cameras_w2c.txt
// or, with a rig, instead of video/:
//   rig/rig.yaml, rig/body_groundtruth.txt, rig/<camera>/ as video/ for each camera
// Every file is written atomically; the same options give byte-identical files.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "sextant/core/camera.h"
#include "sextant/core/rigid3.h"
#include "sextant/features/extractor.h"
#include "sextant/sfm/ply.h"
#include "sextant/sfm/reconstruction.h"
#include "sextant/synth/render.h"
#include "sextant/synth/rig.h"
#include "sextant/synth/scene.h"

namespace sextant::synth {

// The default camera: 640x480, fx = fy = 525, principal point at the image centre
// ((w-1)/2, (h-1)/2 in Sextant's convention), no distortion.
Camera DefaultCamera(int width = 640, int height = 480);

// A camera at `centre` looking at `target` with world z up in the image, turned by `roll`
// (radians) about its optical axis.
Rigid3 LookAt(const Eigen::Vector3d& centre, const Eigen::Vector3d& target, double roll = 0);

// About `count` views around the table from above, as in the paper's desk photographs.
std::vector<Rigid3> TrainingPoses(int count, std::uint64_t seed);
// Held-out views between and beside the training ones.
std::vector<Rigid3> QueryPoses(int count, std::uint64_t seed);

// A smooth hand-held walk part of the way around the table: slow drift in azimuth, height and
// distance, a wandering look-at point, hand shake (a few small sinusoids) and, every few
// seconds, a fast turn away and back (a raised-cosine pan of 20-35 degrees over 0.4-0.6 s, at
// most about 275 deg/s). `turn_speed` shortens every turn by that factor: 2 peaks near 550 deg/s,
// the fastest a hand swings a camera.
class HandheldTrajectory {
 public:
  HandheldTrajectory(std::uint64_t seed, double duration, double turn_speed = 1);
  Rigid3 At(double t) const;  // cam_from_world at time t (seconds)

 private:
  double phase_[12] = {};
  double azimuth0_ = 0, direction_ = 1;
  struct Turn {
    double start, duration, pan, tilt;
  };
  std::vector<Turn> turns_;
};

// The body's path: the video's hand-held walk (HandheldTrajectory), the body at the video
// camera's centre and turning with it, level when that camera looks 50 degrees down at the
// table. So the body drifts around the table facing it, with the hand's shake and fast turns.
class RigTrajectory {
 public:
  RigTrajectory(std::uint64_t seed, double duration) : hand_(seed, duration) {}
  Rigid3 WorldFromBody(double t) const;

 private:
  HandheldTrajectory hand_;
};

// Body poses (world_from_body) spread evenly around the table, facing it within +-20 degrees,
// nearly level, at the heights and distances of RigTrajectory: every rig camera's view from
// them joins the training views, so that the map covers all the directions the cameras look.
std::vector<Rigid3> RigTrainingBodies(int count, std::uint64_t seed);

struct SparseModelOptions {
  ExtractorOptions extractor;
  // Keypoints of different views that back-project within this distance (metres) onto one
  // face are one 3D point.
  double merge_distance = 0.002;
  // A view observes a point when it is visible there and a keypoint lies this close (pixels)
  // to its projection.
  double max_reprojection_px = 1.0;
  int min_views = 2;
  int num_threads = 0;
  bool show_progress = true;

  void Check() const;  // throws InputError naming the field
};

// A COLMAP-like reconstruction of posed views of the scene: SIFT on each (grey) image, each
// keypoint back-projected through the exact geometry, keypoints of several views merged into
// one point, and a point kept with its track when at least min_views views see it (visible,
// facing the camera, and with a keypoint within max_reprojection_px of the projection). Every
// keypoint is a points2D entry of its image; those in a track name their point.
Reconstruction MakeSparseModel(const Scene& scene, const Camera& camera,
                               const std::vector<std::string>& names,
                               const std::vector<Rigid3>& poses,
                               const std::vector<cv::Mat>& gray_images,
                               const SparseModelOptions& options);

// Samples the faces on a grid of `spacing` metres and keeps the samples that at least
// `min_views` of the views see, with exact normals and shaded colours (like a PMVS cloud).
PointCloud MakeDenseCloud(const Scene& scene, const Camera& camera,
                          const std::vector<Rigid3>& poses, double spacing, int min_views,
                          int num_threads);

// Whether a view sees a world point: within the camera model's domain (`domain`, the camera's
// Domain(), computed once by the caller), inside the image, its surface facing the camera and
// no other surface in between.
bool Visible(const Scene& scene, const Camera& camera, const CameraDomain& domain,
             const Rigid3& cam_from_world, const Eigen::Vector3d& point,
             const Eigen::Vector3d& normal);

struct CaptureOptions {
  SceneOptions scene;
  // Any model of core/camera.h. PINHOLE and OPENCV follow the terms set (OPENCV when k1, k2,
  // p1 or p2 is not 0).
  Camera camera = DefaultCamera();
  int train_views = 25;
  int query_views = 8;
  double video_seconds = 10;  // 0: no video
  int fps = 30;
  int supersample = 3;
  double noise_sigma = 0;    // video only, grey levels
  bool motion_blur = false;  // video only: sub-pixel samples spread over half a frame time
  double turn_speed = 1;     // video only: the hand-held walk's turns this many times faster
  double cloud_spacing = 0.004;
  SparseModelOptions sparse;
  // With cameras: the video is the rig's (rig/ instead of video/, along RigTrajectory), and
  // train/ also holds each camera's view from rig.train_sets bodies. Cameras that look away from
  // the table want scene.room.
  RigOptions rig;
  bool force = false;  // write into a non-empty folder (its train/, query/, video/, rig/ go)
  int num_threads = 0;
  bool show_progress = true;

  void Check() const;  // throws InputError naming the field
};

struct CaptureSummary {
  std::size_t train_images = 0, query_images = 0, video_frames = 0;
  std::size_t points3d = 0, observations = 0, cloud_points = 0;
  double seconds_per_frame = 0;  // wall time of rendering one training view, all threads
  double seconds_total = 0;
};

// Writes the whole capture under `out`. Throws InputError when `out` is a non-empty folder and
// force is off, or an option is invalid; IoError when writing fails.
CaptureSummary WriteCapture(const CaptureOptions& options, const std::filesystem::path& out);

// Writes an image as PNG atomically.
void WritePng(const cv::Mat& image, const std::filesystem::path& path);

}  // namespace sextant::synth
