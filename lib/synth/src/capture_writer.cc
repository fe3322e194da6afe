// Writing a whole capture: rendered views as PNG, their poses, the SfM model, the dense cloud
// and the video with its ground truth.
#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <opencv2/imgcodecs.hpp>

#include "sextant/core/atomic_file.h"
#include "sextant/core/error.h"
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
  RenderOptions render;
  render.supersample = supersample;
  render.noise_sigma = noise_sigma;
  render.Check();
  if (!(cloud_spacing >= 0.001 && cloud_spacing <= 0.1)) {
    throw InputError("cloud_spacing must be in [0.001, 0.1] metres");
  }
  sparse.Check();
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
  for (const char* sub : {"train", "query", "video"}) {
    std::filesystem::remove_all(out / sub, error);
    if (error) throw IoError("cannot remove " + (out / sub).string() + ": " + error.message());
  }
}

// Training views, their model and dense cloud, under out/train.
void WriteTraining(const Scene& scene, const Camera& camera, const CaptureOptions& options,
                   const std::filesystem::path& out, CaptureSummary* summary) {
  const std::vector<Rigid3> train = TrainingPoses(options.train_views, options.scene.seed);
  std::vector<std::string> train_names;
  for (int i = 0; i < options.train_views; ++i) {
    train_names.push_back(fmt::format("train_{:03d}.png", i));
  }
  const auto render_start = std::chrono::steady_clock::now();
  const std::vector<cv::Mat> gray =
      RenderViews(scene, camera, train, train_names, out / "train" / "images", options,
                  "synth: training views");
  summary->seconds_per_frame =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - render_start).count() /
      options.train_views;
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

// The hand-held video under out/video: frames, their timestamps and the ground truth.
void WriteVideo(const Scene& scene, const Camera& camera, const CaptureOptions& options, int frames,
                const std::filesystem::path& out) {
  const std::uint64_t seed = options.scene.seed;
  const HandheldTrajectory trajectory(seed, options.video_seconds);
  const std::filesystem::path dir = out / "video";
  CreateDirectories(dir / "frames");
  std::vector<Rigid3> poses(static_cast<std::size_t>(frames));
  std::vector<std::string> names(static_cast<std::size_t>(frames));
  ParallelOptions parallel;
  parallel.num_threads = options.num_threads;
  parallel.label = "synth: video frames";
  parallel.show_progress = options.show_progress;
  const int samples = options.supersample * options.supersample;
  ParallelFor(
      static_cast<std::size_t>(frames),
      [&](std::size_t i) {
        const double t = static_cast<double>(i) / options.fps;
        poses[i] = trajectory.At(t);
        names[i] = fmt::format("{:06d}.png", i);
        // Motion blur: the sub-pixel samples spread over an exposure of half a frame.
        std::vector<Rigid3> exposure = {poses[i]};
        if (options.motion_blur) {
          exposure.clear();
          const double shutter = 0.5 / options.fps;
          for (int s = 0; s < samples; ++s) {
            exposure.push_back(trajectory.At(t + ((s + 0.5) / samples - 0.5) * shutter));
          }
        }
        RenderOptions render;
        render.supersample = options.supersample;
        render.noise_sigma = options.noise_sigma;
        render.noise_seed = HashMix(seed, 0xf4a3e000ULL + i);
        WritePng(RenderImage(scene, camera, exposure, render), dir / "frames" / names[i]);
      },
      parallel);
  WriteFileAtomically(dir / "rgb.txt", [&](std::ostream& o) {
    o << "# color images\n# sextant synth, seed " << seed << "\n# timestamp filename\n";
    for (int i = 0; i < frames; ++i) {
      o << fmt::format("{:.6f} frames/{}\n", static_cast<double>(i) / options.fps,
                       names[static_cast<std::size_t>(i)]);
    }
  });
  WriteFileAtomically(dir / "groundtruth.txt", [&](std::ostream& o) {
    o << "# ground truth trajectory: camera pose in the world (world_from_cam)\n"
         "# world: metres, z up, table top z = 0\n# timestamp tx ty tz qx qy qz qw\n";
    for (int i = 0; i < frames; ++i) {
      const Rigid3 world_from_cam = poses[static_cast<std::size_t>(i)].Inverse();
      const Eigen::Quaterniond& q = world_from_cam.rotation;
      const Eigen::Vector3d& c = world_from_cam.translation;
      o << fmt::format("{:.6f} {:.9f} {:.9f} {:.9f} {:.9f} {:.9f} {:.9f} {:.9f}\n",
                       static_cast<double>(i) / options.fps, c.x(), c.y(), c.z(), q.x(), q.y(),
                       q.z(), q.w());
    }
  });
  WritePosedCameras(PosedCameras(camera, names, poses), dir / "cameras_w2c.txt");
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
    WriteVideo(scene, camera, options, frames, out);
    summary.video_frames = static_cast<std::size_t>(frames);
  }
  summary.seconds_total =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

}  // namespace sextant::synth
