// Writing a whole capture: rendered views as PNG, their poses, the SfM model, the dense cloud
// and the video (or the rig's, one per camera) with its ground truth.
#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <opencv2/imgcodecs.hpp>

#include "sextant/core/atomic_file.h"
#include "sextant/core/error.h"
#include "sextant/core/intrinsics.h"
#include "sextant/core/parallel.h"
#include "sextant/evaluation/pose_list.h"
#include "sextant/sfm/colmap.h"
#include "sextant/synth/dataset.h"
#include "sextant/synth/random.h"

namespace sextant::synth {

void CaptureOptions::Check() const {
  scene.Check();
  if (std::string problem = camera.Validate(); !problem.empty()) {
    throw InputError("camera: " + problem);
  }
  if (train_views < 2 || train_views > 1000) throw InputError("train_views must be in [2, 1000]");
  if (query_views < 0 || query_views > 1000) throw InputError("query_views must be in [0, 1000]");
  if (!(video_seconds >= 0 && video_seconds <= 3600)) {
    throw InputError("video_seconds must be in [0, 3600]");
  }
  if (fps < 1 || fps > 240) throw InputError("fps must be in [1, 240]");
  if (!(turn_speed >= 0.25 && turn_speed <= 8)) throw InputError("turn_speed must be in [0.25, 8]");
  RenderOptions render;
  render.supersample = supersample;
  render.noise_sigma = noise_sigma;
  render.Check();
  if (!(cloud_spacing >= 0.001 && cloud_spacing <= 0.1)) {
    throw InputError("cloud_spacing must be in [0.001, 0.1] metres");
  }
  sparse.Check();
  rig.Check();
  if (num_threads < 0) throw InputError("num_threads must be >= 0");
}

namespace {

std::vector<std::uint8_t> WritePngBytes(const cv::Mat& image, const std::filesystem::path& path) {
  std::vector<std::uint8_t> bytes;
  if (!cv::imencode(".png", image, bytes)) throw IoError("cannot encode PNG: " + path.string());
  WriteFileAtomically(path, [&](std::ostream& out) {
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
  });
  return bytes;
}

}  // namespace

void WritePng(const cv::Mat& image, const std::filesystem::path& path) {
  WritePngBytes(image, path);
}

namespace {

void CreateDirectories(const std::filesystem::path& dir) {
  std::error_code error;
  std::filesystem::create_directories(dir, error);
  if (error) throw IoError("cannot create folder " + dir.string() + ": " + error.message());
}

// Renders views in parallel (one per thread), writes them as PNG and returns them in grey as a
// reader of the PNG would see them.
std::vector<cv::Mat> RenderViews(const Scene& scene, const Camera& camera,
                                 const std::vector<Rigid3>& poses,
                                 const std::vector<std::string>& names,
                                 const std::filesystem::path& dir, const CaptureOptions& options,
                                 const std::string& label) {
  CreateDirectories(dir);
  std::vector<cv::Mat> gray(poses.size());
  ParallelOptions parallel;
  parallel.num_threads = options.num_threads;
  parallel.label = label;
  parallel.show_progress = options.show_progress;
  RenderOptions render;
  render.supersample = options.supersample;
  ParallelFor(
      poses.size(),
      [&](std::size_t i) {
        const cv::Mat image = RenderImage(scene, camera, std::span(&poses[i], 1), render);
        const std::vector<std::uint8_t> bytes = WritePngBytes(image, dir / names[i]);
        // Decoded from the PNG, so that SIFT sees exactly what a reader of the file sees.
        gray[i] = cv::imdecode(bytes, cv::IMREAD_GRAYSCALE);
      },
      parallel);
  return gray;
}

std::vector<PosedCamera> PosedCameras(const Camera& camera, const std::vector<std::string>& names,
                                      const std::vector<Rigid3>& poses) {
  std::vector<PosedCamera> list;
  // The list holds the pinhole part; the lens is in the COLMAP model.
  const Camera pinhole = Camera::FromParams(CameraModel::kPinhole, camera.width, camera.height,
                                            {camera.fx, camera.fy, camera.cx, camera.cy});
  for (std::size_t i = 0; i < poses.size(); ++i) list.push_back({names[i], pinhole, poses[i]});
  return list;
}

// An existing `out` must be an empty folder, or with force its earlier views and frames go.
void PrepareOutput(const std::filesystem::path& out, bool force) {
  std::error_code error;
  if (!std::filesystem::exists(out, error)) return;
  if (!std::filesystem::is_directory(out, error)) ThrowInputError(out, "not a folder");
  if (std::filesystem::is_empty(out, error)) return;
  if (!force) ThrowInputError(out, "folder is not empty, and force (writing over it) is not set");
  // Stale frames or views of an earlier run must not mix with this one's.
  for (const char* sub : {"train", "query", "video", "rig"}) {
    std::filesystem::remove_all(out / sub, error);
    if (error) throw IoError("cannot remove " + (out / sub).string() + ": " + error.message());
  }
}

// Training views, their model and dense cloud, under out/train.
void WriteTraining(const Scene& scene, const Camera& camera, const CaptureOptions& options,
                   const std::filesystem::path& out, CaptureSummary* summary) {
  std::vector<Rigid3> train = TrainingPoses(options.train_views, options.scene.seed);
  std::vector<std::string> train_names;
  for (int i = 0; i < options.train_views; ++i) {
    train_names.push_back(fmt::format("train_{:03d}.png", i));
  }
  // Every rig camera's view from bodies all around: the map covers where each one looks.
  const std::vector<Rigid3> bodies =
      RigTrainingBodies(options.rig.enabled() ? options.rig.train_sets : 0, options.scene.seed);
  for (std::size_t b = 0; b < bodies.size(); ++b) {
    for (const RigCamera& c : options.rig.cameras) {
      train.push_back((bodies[b] * c.base_from_cam).Inverse());
      train_names.push_back(fmt::format("train_rig_{:03d}_{}.png", b, c.name));
    }
  }
  const auto render_start = std::chrono::steady_clock::now();
  const std::vector<cv::Mat> gray =
      RenderViews(scene, camera, train, train_names, out / "train" / "images", options,
                  "synth: training views");
  summary->seconds_per_frame =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - render_start).count() /
      static_cast<double>(train.size());
  summary->train_images = train.size();
  WritePosedCameras(PosedCameras(camera, train_names, train), out / "train" / "cameras_w2c.txt");
  SparseModelOptions sparse = options.sparse;
  sparse.num_threads = options.num_threads;
  sparse.show_progress = options.show_progress;
  const Reconstruction rec = MakeSparseModel(scene, camera, train_names, train, gray, sparse);
  WriteColmapText(rec, out / "train" / "colmap" / "sparse_txt");
  summary->points3d = rec.points.size();
  for (const Point3D& p : rec.points) summary->observations += p.track.size();
  const PointCloud cloud =
      MakeDenseCloud(scene, camera, train, options.cloud_spacing, 2, options.num_threads);
  WritePly(cloud, out / "train" / "cloud.ply");
  summary->cloud_points = cloud.positions.size();
}

// Held-out views under out/query.
void WriteQueries(const Scene& scene, const Camera& camera, const CaptureOptions& options,
                  const std::filesystem::path& out, CaptureSummary* summary) {
  const std::vector<Rigid3> query = QueryPoses(options.query_views, options.scene.seed);
  std::vector<std::string> names;
  for (int i = 0; i < options.query_views; ++i) names.push_back(fmt::format("query_{:03d}.png", i));
  RenderViews(scene, camera, query, names, out / "query" / "images", options, "synth: query views");
  WritePosedCameras(PosedCameras(camera, names, query), out / "query" / "cameras_w2c.txt");
  summary->query_images = query.size();
}

// One camera's video: where it is when, and what happens to its frames.
struct VideoTrack {
  std::function<Rigid3(double)> cam_from_world;  // at time t, seconds
  double offset_s = 0;  // frame i at i / fps + offset_s, rendered and stamped (out of sync)
  double black_from_s = std::numeric_limits<double>::infinity();  // a covered lens from then on
  std::uint64_t noise_seed = 0;
  std::string label;
};

// TUM poses: a timestamp, then world_from_<what> as tx ty tz qx qy qz qw.
void WriteTumPoses(const std::filesystem::path& path, const std::string& what,
                   const std::vector<double>& times, const std::vector<Rigid3>& world_from) {
  WriteFileAtomically(path, [&](std::ostream& o) {
    o << "# ground truth trajectory: " << what
      << "\n# world: metres, z up, table top z = 0\n# timestamp tx ty tz qx qy qz qw\n";
    for (std::size_t i = 0; i < times.size(); ++i) {
      const Eigen::Quaterniond& q = world_from[i].rotation;
      const Eigen::Vector3d& c = world_from[i].translation;
      o << fmt::format("{:.6f} {:.9f} {:.9f} {:.9f} {:.9f} {:.9f} {:.9f} {:.9f}\n", times[i], c.x(),
                       c.y(), c.z(), q.x(), q.y(), q.z(), q.w());
    }
  });
}

// A video under `dir`: frames/, their timestamps (rgb.txt), the ground truth and the camera list.
void WriteVideo(const Scene& scene, const Camera& camera, const CaptureOptions& options, int frames,
                const VideoTrack& track, const std::filesystem::path& dir) {
  CreateDirectories(dir / "frames");
  const auto count = static_cast<std::size_t>(frames);
  std::vector<Rigid3> poses(count);
  std::vector<std::string> names(count);
  std::vector<double> times(count);
  ParallelOptions parallel;
  parallel.num_threads = options.num_threads;
  parallel.label = track.label;
  parallel.show_progress = options.show_progress;
  const int samples = options.supersample * options.supersample;
  ParallelFor(
      count,
      [&](std::size_t i) {
        const double t = static_cast<double>(i) / options.fps + track.offset_s;
        times[i] = t;
        poses[i] = track.cam_from_world(t);
        names[i] = fmt::format("{:06d}.png", i);
        if (t >= track.black_from_s) {
          WritePng(cv::Mat::zeros(camera.height, camera.width, CV_8UC3), dir / "frames" / names[i]);
          return;
        }
        // Motion blur: the sub-pixel samples spread over an exposure of half a frame.
        std::vector<Rigid3> exposure = {poses[i]};
        if (options.motion_blur) {
          exposure.clear();
          const double shutter = 0.5 / options.fps;
          for (int s = 0; s < samples; ++s) {
            exposure.push_back(track.cam_from_world(t + ((s + 0.5) / samples - 0.5) * shutter));
          }
        }
        RenderOptions render;
        render.supersample = options.supersample;
        render.noise_sigma = options.noise_sigma;
        render.noise_seed = HashMix(track.noise_seed, 0xf4a3e000ULL + i);
        WritePng(RenderImage(scene, camera, exposure, render), dir / "frames" / names[i]);
      },
      parallel);
  WriteFileAtomically(dir / "rgb.txt", [&](std::ostream& o) {
    o << "# color images\n# sextant synth, seed " << options.scene.seed
      << "\n# timestamp filename\n";
    for (std::size_t i = 0; i < count; ++i) {
      o << fmt::format("{:.6f} frames/{}\n", times[i], names[i]);
    }
  });
  std::vector<Rigid3> world_from_cam;
  for (const Rigid3& pose : poses) world_from_cam.push_back(pose.Inverse());
  WriteTumPoses(dir / "groundtruth.txt", "camera pose in the world (world_from_cam)", times,
                world_from_cam);
  WritePosedCameras(PosedCameras(camera, names, poses), dir / "cameras_w2c.txt");
}

// The hand-held video under out/video.
void WriteHandheldVideo(const Scene& scene, const Camera& camera, const CaptureOptions& options,
                        int frames, const std::filesystem::path& out) {
  const HandheldTrajectory trajectory(options.scene.seed, options.video_seconds,
                                      options.turn_speed);
  VideoTrack track;
  track.cam_from_world = [&](double t) { return trajectory.At(t); };
  track.noise_seed = options.scene.seed;
  track.label = "synth: video frames";
  WriteVideo(scene, camera, options, frames, track, out / "video");
}

// rig/rig.yaml: sextantd's `cameras:` list, with what is true of each camera in comments.
void WriteRigYaml(const Camera& camera, const RigOptions& rig, const std::filesystem::path& path) {
  WriteFileAtomically(path, [&](std::ostream& o) {
    o << "# sextant synth --rig: the rig as sextantd's `cameras:` list (paths relative to this\n"
         "# folder; add `map:` to make it a config). camera_in_base is the camera's optical frame\n"
         "# (z forward, x right, y down) in the body's (x forward, y left, z up); the body's true\n"
         "# path is body_groundtruth.txt, each camera's <name>/groundtruth.txt.\n"
         "cameras:\n";
    // Rounding residue (1e-17 where a value is 0) would only make the numbers hard to read.
    auto clean = [](double v) { return std::abs(v) < 1e-14 ? 0.0 : v; };
    for (const RigCamera& c : rig.cameras) {
      const Eigen::Vector3d t = c.base_from_cam.translation.unaryExpr(clean);
      const Eigen::Vector4d q = c.base_from_cam.rotation.coeffs().unaryExpr(clean);
      o << "  - name: " << c.name << "\n";
      if (const auto it = rig.offset_s.find(c.name); it != rig.offset_s.end()) {
        o << fmt::format("    # out of sync: frames rendered and stamped at t + {} s\n",
                         it->second);
      }
      if (const auto it = rig.cover_from_s.find(c.name); it != rig.cover_from_s.end()) {
        o << fmt::format("    # covered: frames black from {} s\n", it->second);
      }
      o << "    source: {type: replay, replay: {path: " << c.name << "/rgb.txt}}\n"
        << "    intrinsics: \"" << FormatIntrinsics(camera) << "\"\n"
        << fmt::format(
               "    camera_in_base: {{x: {:.12g}, y: {:.12g}, z: {:.12g}, qx: {:.12g}, qy: "
               "{:.12g}, qz: {:.12g}, qw: {:.12g}}}\n",
               t.x(), t.y(), t.z(), q[0], q[1], q[2], q[3]);
    }
  });
}

// The rig's video under out/rig: one video per camera along RigTrajectory, the body's path and
// rig.yaml.
void WriteRigVideo(const Scene& scene, const Camera& camera, const CaptureOptions& options,
                   int frames, const std::filesystem::path& out) {
  const RigTrajectory body(options.scene.seed, options.video_seconds);
  const RigOptions& rig = options.rig;
  for (std::size_t k = 0; k < rig.cameras.size(); ++k) {
    const RigCamera& c = rig.cameras[k];
    VideoTrack track;
    track.cam_from_world = [&](double t) {
      return (body.WorldFromBody(t) * c.base_from_cam).Inverse();
    };
    if (const auto it = rig.offset_s.find(c.name); it != rig.offset_s.end()) {
      track.offset_s = it->second;
    }
    if (const auto it = rig.cover_from_s.find(c.name); it != rig.cover_from_s.end()) {
      track.black_from_s = it->second;
    }
    track.noise_seed = HashMix(options.scene.seed, 0x819c0000ULL + k);
    track.label = "synth: rig " + c.name;
    WriteVideo(scene, camera, options, frames, track, out / "rig" / c.name);
  }
  std::vector<double> times;
  std::vector<Rigid3> world_from_body;
  for (int i = 0; i < frames; ++i) {
    times.push_back(static_cast<double>(i) / options.fps);
    world_from_body.push_back(body.WorldFromBody(times.back()));
  }
  WriteTumPoses(out / "rig" / "body_groundtruth.txt",
                "body pose in the world (world_from_body; x forward, y left, z up)", times,
                world_from_body);
  WriteRigYaml(camera, rig, out / "rig" / "rig.yaml");
}

}  // namespace

CaptureSummary WriteCapture(const CaptureOptions& options, const std::filesystem::path& out) {
  options.Check();
  const auto start = std::chrono::steady_clock::now();
  PrepareOutput(out, options.force);
  CaptureSummary summary;
  const Scene scene = BuildScene(options.scene);
  Camera camera = options.camera;
  if (camera.model == CameraModel::kPinhole || camera.model == CameraModel::kOpenCV) {
    camera.model = camera.HasDistortion() ? CameraModel::kOpenCV : CameraModel::kPinhole;
  }
  WriteTraining(scene, camera, options, out, &summary);
  if (options.query_views > 0) WriteQueries(scene, camera, options, out, &summary);
  const int frames = static_cast<int>(std::lround(options.video_seconds * options.fps));
  if (frames > 0) {
    if (options.rig.enabled()) {
      WriteRigVideo(scene, camera, options, frames, out);
    } else {
      WriteHandheldVideo(scene, camera, options, frames, out);
    }
    summary.video_frames = static_cast<std::size_t>(frames);
  }
  summary.seconds_total =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

}  // namespace sextant::synth
