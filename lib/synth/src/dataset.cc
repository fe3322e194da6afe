#include "sextant/synth/dataset.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <opencv2/imgcodecs.hpp>
#include <unordered_map>

#include "sextant/core/atomic_file.h"
#include "sextant/core/error.h"
#include "sextant/core/parallel.h"
#include "sextant/core/pixel_convention.h"
#include "sextant/features/keypoint_grid.h"
#include "sextant/sfm/colmap.h"
#include "sextant/sfm/posed_cameras.h"
#include "sextant/synth/random.h"

namespace sextant::synth {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

Eigen::Vector3d Spherical(double azimuth, double elevation, double distance) {
  return distance * Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth),
                                    std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
}

// 0.5 (1 - cos) over [start, start + duration]: a bump whose slope is zero at both ends, so
// the trajectory stays smooth through a fast turn.
double Bump(double t, double start, double duration) {
  if (t <= start || t >= start + duration) return 0;
  return 0.5 * (1 - std::cos(2 * kPi * (t - start) / duration));
}

}  // namespace

Camera DefaultCamera(int width, int height) {
  Camera c;
  c.model = CameraModel::kPinhole;
  c.width = width;
  c.height = height;
  c.fx = c.fy = 525.0 * width / 640.0;
  c.cx = (width - 1) / 2.0;
  c.cy = (height - 1) / 2.0;
  return c;
}

Rigid3 LookAt(const Eigen::Vector3d& centre, const Eigen::Vector3d& target, double roll) {
  const Eigen::Vector3d z = (target - centre).normalized();
  Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ());
  // Looking straight down: pick image right along world x.
  x = x.norm() > 1e-9 ? x.normalized() : Eigen::Vector3d::UnitX();
  const Eigen::Vector3d y = z.cross(x);  // image down: world z points up in the image
  Eigen::Matrix3d world_from_cam;
  world_from_cam << x, y, z;
  world_from_cam = world_from_cam * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).matrix();
  Rigid3 cam_from_world;
  cam_from_world.rotation = Eigen::Quaterniond(world_from_cam.transpose()).normalized();
  cam_from_world.translation = -(cam_from_world.rotation * centre);
  return cam_from_world;
}

std::vector<Rigid3> TrainingPoses(int count, std::uint64_t seed) {
  Rng rng(HashMix(seed, 0x7a1));
  std::vector<Rigid3> poses;
  const double step = 2 * kPi / std::max(count, 1);
  for (int i = 0; i < count; ++i) {
    const double azimuth = i * step + rng.Uniform(-0.25, 0.25) * step;
    const double elevation = rng.Uniform(35, 65) * kDeg;
    const double distance = rng.Uniform(0.8, 1.0);
    const Eigen::Vector3d target(rng.Uniform(-0.06, 0.06), rng.Uniform(-0.04, 0.04),
                                 rng.Uniform(0.0, 0.05));
    poses.push_back(
        LookAt(target + Spherical(azimuth, elevation, distance), target, rng.Uniform(-0.08, 0.08)));
  }
  return poses;
}

std::vector<Rigid3> QueryPoses(int count, std::uint64_t seed) {
  Rng rng(HashMix(seed, 0x9e7));
  std::vector<Rigid3> poses;
  const double step = 2 * kPi / std::max(count, 1);
  for (int i = 0; i < count; ++i) {
    const double azimuth = (i + 0.5) * step + rng.Uniform(-0.3, 0.3) * step;
    const double elevation = rng.Uniform(30, 70) * kDeg;
    const double distance = rng.Uniform(0.7, 1.05);
    const Eigen::Vector3d target(rng.Uniform(-0.1, 0.1), rng.Uniform(-0.07, 0.07),
                                 rng.Uniform(0.0, 0.06));
    poses.push_back(
        LookAt(target + Spherical(azimuth, elevation, distance), target, rng.Uniform(-0.12, 0.12)));
  }
  return poses;
}

HandheldTrajectory::HandheldTrajectory(std::uint64_t seed, double duration) {
  Rng rng(HashMix(seed, 0x71de0));
  for (double& p : phase_) p = rng.Uniform(0, 2 * kPi);
  azimuth0_ = rng.Uniform(0, 2 * kPi);
  direction_ = rng.Bernoulli(0.5) ? 1.0 : -1.0;
  for (double t = rng.Uniform(1.0, 2.5);;) {
    const double d = rng.Uniform(0.4, 0.6);
    if (t + d > duration) break;
    const double pan = (rng.Bernoulli(0.5) ? 1 : -1) * rng.Uniform(20, 35) * kDeg;
    turns_.push_back({t, d, pan, rng.Uniform(-8, 8) * kDeg});
    t += d + rng.Uniform(2.0, 4.0);
  }
}

Rigid3 HandheldTrajectory::At(double t) const {
  const double* f = phase_;
  const double azimuth = azimuth0_ + direction_ * (0.16 * t + 0.12 * std::sin(0.5 * t + f[0]));
  const double elevation = (50 + 8 * std::sin(0.4 * t + f[1])) * kDeg;
  const double distance = 0.85 + 0.08 * std::sin(0.3 * t + f[2]);
  const Eigen::Vector3d target(0.07 * std::sin(0.45 * t + f[3]), 0.05 * std::sin(0.55 * t + f[4]),
                               0.03);
  // Hand shake: millimetres at a few hertz.
  const double w = 2 * kPi;
  const Eigen::Vector3d shake =
      0.002 * Eigen::Vector3d(std::sin(w * 1.3 * t + f[5]), std::sin(w * 1.7 * t + f[6]),
                              std::sin(w * 2.3 * t + f[7])) +
      Eigen::Vector3d::Constant(0.001 * std::sin(w * 4.1 * t + f[8]));
  const double roll = 0.03 * std::sin(0.7 * t + f[9]) + 0.004 * std::sin(w * 3.1 * t + f[10]);
  const Eigen::Vector3d centre = target + Spherical(azimuth, elevation, distance) + shake;
  double pan = 0, tilt = 0.003 * std::sin(w * 2.7 * t + f[11]);
  for (const Turn& turn : turns_) {
    const double b = Bump(t, turn.start, turn.duration);
    pan += turn.pan * b;
    tilt += turn.tilt * b;
  }
  const Rigid3 base = LookAt(centre, target, roll);
  // Pan about the world vertical and tilt about the camera's x axis, both at the camera centre.
  const Eigen::Quaterniond world_from_cam =
      Eigen::Quaterniond(Eigen::AngleAxisd(pan, Eigen::Vector3d::UnitZ())) *
      base.rotation.conjugate() *
      Eigen::Quaterniond(Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitX()));
  Rigid3 pose;
  pose.rotation = world_from_cam.conjugate().normalized();
  pose.translation = -(pose.rotation * centre);
  return pose;
}

void SparseModelOptions::Check() const {
  extractor.Check();
  if (!(merge_distance > 0 && merge_distance < 0.1)) {
    throw InputError("merge_distance must be in (0, 0.1) metres");
  }
  if (!(max_reprojection_px > 0 && max_reprojection_px <= 10)) {
    throw InputError("max_reprojection_px must be in (0, 10]");
  }
  if (min_views < 2) throw InputError("min_views must be >= 2");
  if (num_threads < 0) throw InputError("num_threads must be >= 0");
}

bool Visible(const Scene& scene, const Camera& camera, const Rigid3& cam_from_world,
             const Eigen::Vector3d& point, const Eigen::Vector3d& normal) {
  const Eigen::Vector3d in_cam = cam_from_world * point;
  if (in_cam.z() <= 1e-6) return false;
  const Eigen::Vector2d uv = camera.ImageFromCam(in_cam);
  if (!InsideImage(uv.x(), uv.y(), camera.width, camera.height)) return false;
  // Strong distortion folds over beyond some radius: there the projection is not what the
  // pixel shows.
  if (camera.HasDistortion() &&
      (camera.NormalizedFromImage(uv) - in_cam.hnormalized()).norm() > 1e-6) {
    return false;
  }
  const Eigen::Vector3d centre = cam_from_world.Centre();
  if (normal.dot(centre - point) <= 0) return false;
  Hit hit;
  // The ray from the centre reaches the point at t = 1; anything met clearly before hides it.
  return !scene.Intersect(centre, point - centre, &hit) || hit.t > 1 - 1e-6;
}

namespace {

std::uint64_t CellKey(const Eigen::Vector3d& p, double cell, int dx = 0, int dy = 0, int dz = 0) {
  auto c = [&](double v, int d) {
    return static_cast<std::uint64_t>(static_cast<std::int64_t>(std::floor(v / cell)) + d) &
           0x1fffffULL;
  };
  return (c(p.x(), dx) << 42) | (c(p.y(), dy) << 21) | c(p.z(), dz);
}

Eigen::Matrix<std::uint8_t, 3, 1> RgbFromBgr(const Eigen::Vector3d& bgr) {
  Eigen::Matrix<std::uint8_t, 3, 1> rgb;
  for (int k = 0; k < 3; ++k) {
    rgb[k] = static_cast<std::uint8_t>(std::clamp(255.0 * bgr[2 - k] + 0.5, 0.0, 255.0));
  }
  return rgb;
}

}  // namespace

Reconstruction MakeSparseModel(const Scene& scene, const Camera& camera,
                               const std::vector<std::string>& names,
                               const std::vector<Rigid3>& poses,
                               const std::vector<cv::Mat>& gray_images,
                               const SparseModelOptions& options) {
  options.Check();
  if (names.size() != poses.size() || poses.size() != gray_images.size()) {
    throw InputError("MakeSparseModel: names, poses and images differ in number");
  }
  const std::size_t num_images = poses.size();
  ParallelOptions parallel;
  parallel.num_threads = options.num_threads;
  parallel.show_progress = options.show_progress;

  // SIFT on every view, and each keypoint back-projected onto the surface it shows.
  std::vector<Features> features(num_images);
  std::vector<std::vector<Hit>> hits(num_images);
  std::vector<std::vector<std::uint8_t>> hit_ok(num_images);
  parallel.label = "synth: SIFT on training views";
  ParallelFor(
      num_images,
      [&](std::size_t i) {
        auto extractor = CreateFeatureExtractor(options.extractor);
        extractor->Extract(gray_images[i], &features[i]);
        hits[i].resize(features[i].size());
        hit_ok[i].resize(features[i].size());
        for (std::size_t k = 0; k < features[i].size(); ++k) {
          const Keypoint& kp = features[i].keypoints[k];
          hit_ok[i][k] =
              CastPixelRay(scene, camera, poses[i], Eigen::Vector2d(kp.x, kp.y), &hits[i][k]);
        }
      },
      parallel);

  // Candidate points: back-projections, one per neighbourhood of merge_distance on a face.
  struct Candidate {
    Eigen::Vector3d point, normal;
    Hit hit;
  };
  std::vector<Candidate> candidates;
  std::unordered_map<std::uint64_t, std::vector<std::size_t>> cells;
  const double r = options.merge_distance;
  for (std::size_t i = 0; i < num_images; ++i) {
    for (std::size_t k = 0; k < hits[i].size(); ++k) {
      if (!hit_ok[i][k]) continue;
      const Hit& h = hits[i][k];
      bool near = false;
      for (int dx = -1; dx <= 1 && !near; ++dx) {
        for (int dy = -1; dy <= 1 && !near; ++dy) {
          for (int dz = -1; dz <= 1 && !near; ++dz) {
            auto it = cells.find(CellKey(h.point, r, dx, dy, dz));
            if (it == cells.end()) continue;
            for (std::size_t c : it->second) {
              if (candidates[c].hit.SurfaceId() == h.SurfaceId() &&
                  (candidates[c].point - h.point).norm() < r) {
                near = true;
                break;
              }
            }
          }
        }
      }
      if (near) continue;
      cells[CellKey(h.point, r)].push_back(candidates.size());
      candidates.push_back({h.point, h.normal, h});
    }
  }

  // Every view that sees a candidate and has a keypoint close to its projection.
  struct Observation {
    std::uint32_t image;
    std::uint32_t keypoint;
    double distance;
  };
  std::vector<KeypointGrid> grids;
  for (std::size_t i = 0; i < num_images; ++i) {
    grids.emplace_back(features[i].keypoints, camera.width, camera.height,
                       std::max(2.0, options.max_reprojection_px));
  }
  std::vector<std::vector<Observation>> observations(candidates.size());
  parallel.label = "synth: tracks";
  ParallelFor(
      candidates.size(),
      [&](std::size_t c) {
        for (std::size_t i = 0; i < num_images; ++i) {
          if (!Visible(scene, camera, poses[i], candidates[c].point, candidates[c].normal)) {
            continue;
          }
          const Eigen::Vector2d uv = camera.ImageFromCam(poses[i] * candidates[c].point);
          const std::int32_t k = grids[i].Nearest(uv.x(), uv.y(), options.max_reprojection_px);
          if (k >= 0) {
            const Keypoint& kp = features[i].keypoints[static_cast<std::size_t>(k)];
            observations[c].push_back({static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(k),
                                       std::hypot(kp.x - uv.x(), kp.y - uv.y())});
          }
        }
      },
      parallel);

  // A keypoint belongs to the candidate that projects closest to it (lowest index on ties).
  std::vector<std::vector<std::pair<double, std::int64_t>>> owner(num_images);
  for (std::size_t i = 0; i < num_images; ++i) {
    owner[i].assign(features[i].size(), {std::numeric_limits<double>::infinity(), -1});
  }
  for (std::size_t c = 0; c < candidates.size(); ++c) {
    for (const Observation& o : observations[c]) {
      auto& slot = owner[o.image][o.keypoint];
      if (o.distance < slot.first) slot = {o.distance, static_cast<std::int64_t>(c)};
    }
  }

  Reconstruction rec;
  Camera model_camera = camera;
  model_camera.model = camera.HasDistortion() ? CameraModel::kOpenCV : CameraModel::kPinhole;
  rec.cameras[1] = model_camera;
  for (std::size_t i = 0; i < num_images; ++i) {
    Image& image = rec.images[static_cast<std::uint32_t>(i + 1)];
    image.id = static_cast<std::uint32_t>(i + 1);
    image.camera_id = 1;
    image.name = names[i];
    image.cam_from_world = poses[i];
    for (const Keypoint& kp : features[i].keypoints) {
      image.points2d.push_back({Eigen::Vector2d(kp.x, kp.y), -1});
    }
  }
  for (std::size_t c = 0; c < candidates.size(); ++c) {
    std::vector<const Observation*> kept;
    for (const Observation& o : observations[c]) {
      if (owner[o.image][o.keypoint].second == static_cast<std::int64_t>(c)) kept.push_back(&o);
    }
    if (static_cast<int>(kept.size()) < options.min_views) continue;
    Point3D p;
    p.id = rec.points.size() + 1;
    p.xyz = candidates[c].point;
    p.rgb = RgbFromBgr(scene.Shade(candidates[c].hit));
    double error = 0;
    for (const Observation* o : kept) {
      p.track.push_back({o->image + 1, o->keypoint});
      rec.images[o->image + 1].points2d[o->keypoint].point3d_id = static_cast<std::int64_t>(p.id);
      error += o->distance;
    }
    p.error = error / static_cast<double>(kept.size());
    rec.points.push_back(std::move(p));
    rec.normals.push_back(candidates[c].normal);
  }
  rec.normal_source = NormalSource::kInput;
  rec.source = "sextant synth";
  return rec;
}

PointCloud MakeDenseCloud(const Scene& scene, const Camera& camera,
                          const std::vector<Rigid3>& poses, double spacing, int min_views,
                          int num_threads) {
  // Grid samples at cell centres of every face but the downward ones; the floor and walls,
  // larger and farther, more sparsely.
  struct Sample {
    int box, face;
    Eigen::Vector2d uv;
  };
  std::vector<Sample> samples;
  for (int b = 0; b < static_cast<int>(scene.boxes.size()); ++b) {
    const SurfaceKind kind = scene.boxes[static_cast<std::size_t>(b)].kind;
    const double step =
        (kind == SurfaceKind::kFloor || kind == SurfaceKind::kWall) ? 4 * spacing : spacing;
    for (int f = 0; f < 5; ++f) {
      const Eigen::Vector2d size = scene.FaceSize(b, f);
      const int nu = std::max(1, static_cast<int>(size.x() / step));
      const int nv = std::max(1, static_cast<int>(size.y() / step));
      for (int v = 0; v < nv; ++v) {
        for (int u = 0; u < nu; ++u) {
          samples.push_back({b, f, {(u + 0.5) * size.x() / nu, (v + 0.5) * size.y() / nv}});
        }
      }
    }
  }
  std::vector<std::uint8_t> keep(samples.size(), 0);
  constexpr std::size_t kChunk = 4096;
  ParallelOptions parallel;
  parallel.num_threads = num_threads;
  ParallelFor((samples.size() + kChunk - 1) / kChunk,
              [&](std::size_t chunk) {
                for (std::size_t s = chunk * kChunk;
                     s < std::min(samples.size(), (chunk + 1) * kChunk); ++s) {
                  const Sample& sample = samples[s];
                  const Eigen::Vector3d p = scene.FacePoint(sample.box, sample.face, sample.uv);
                  const Eigen::Vector3d n = scene.FaceNormal(sample.box, sample.face);
                  int seen = 0;
                  for (std::size_t i = 0; i < poses.size() && seen < min_views; ++i) {
                    if (Visible(scene, camera, poses[i], p, n)) ++seen;
                  }
                  keep[s] = seen >= min_views;
                }
              },
              parallel);
  PointCloud cloud;
  for (std::size_t s = 0; s < samples.size(); ++s) {
    if (!keep[s]) continue;
    Hit hit;
    hit.box = samples[s].box;
    hit.face = samples[s].face;
    hit.uv = samples[s].uv;
    hit.point = scene.FacePoint(hit.box, hit.face, hit.uv);
    hit.normal = scene.FaceNormal(hit.box, hit.face);
    cloud.positions.push_back(hit.point);
    cloud.normals.push_back(hit.normal);
    cloud.colors.push_back(RgbFromBgr(scene.Shade(hit)));
  }
  return cloud;
}

void CaptureOptions::Check() const {
  scene.Check();
  if (std::string problem = camera.Validate(); !problem.empty()) {
    throw InputError("camera: " + problem);
  }
  if (camera.p1 != 0 || camera.p2 != 0) throw InputError("camera: p1 and p2 must be 0");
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
  Camera pinhole = camera;  // the list holds the pinhole part; distortion is in the COLMAP model
  pinhole.model = CameraModel::kPinhole;
  pinhole.k1 = pinhole.k2 = pinhole.p1 = pinhole.p2 = 0;
  for (std::size_t i = 0; i < poses.size(); ++i) list.push_back({names[i], pinhole, poses[i]});
  return list;
}

}  // namespace

CaptureSummary WriteCapture(const CaptureOptions& options, const std::filesystem::path& out) {
  options.Check();
  const auto start = std::chrono::steady_clock::now();
  std::error_code error;
  if (std::filesystem::exists(out, error)) {
    if (!std::filesystem::is_directory(out, error)) ThrowInputError(out, "not a folder");
    if (!std::filesystem::is_empty(out, error)) {
      if (!options.force) {
        ThrowInputError(out, "folder is not empty, and force (writing over it) is not set");
      }
      // Stale frames or views of an earlier run must not mix with this one's.
      for (const char* sub : {"train", "query", "video"}) {
        std::filesystem::remove_all(out / sub, error);
        if (error) throw IoError("cannot remove " + (out / sub).string() + ": " + error.message());
      }
    }
  }
  CaptureSummary summary;
  const Scene scene = BuildScene(options.scene);
  Camera camera = options.camera;
  camera.model = camera.HasDistortion() ? CameraModel::kOpenCV : CameraModel::kPinhole;
  const std::uint64_t seed = options.scene.seed;

  // Training views, their model and dense cloud.
  const std::vector<Rigid3> train = TrainingPoses(options.train_views, seed);
  std::vector<std::string> train_names;
  for (int i = 0; i < options.train_views; ++i) {
    train_names.push_back(fmt::format("train_{:03d}.png", i));
  }
  const auto render_start = std::chrono::steady_clock::now();
  const std::vector<cv::Mat> gray =
      RenderViews(scene, camera, train, train_names, out / "train" / "images", options,
                  "synth: training views");
  summary.seconds_per_frame =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - render_start).count() /
      options.train_views;
  summary.train_images = train.size();
  WritePosedCameras(PosedCameras(camera, train_names, train), out / "train" / "cameras_w2c.txt");
  SparseModelOptions sparse = options.sparse;
  sparse.num_threads = options.num_threads;
  sparse.show_progress = options.show_progress;
  const Reconstruction rec = MakeSparseModel(scene, camera, train_names, train, gray, sparse);
  WriteColmapText(rec, out / "train" / "colmap" / "sparse_txt");
  summary.points3d = rec.points.size();
  for (const Point3D& p : rec.points) summary.observations += p.track.size();
  const PointCloud cloud =
      MakeDenseCloud(scene, camera, train, options.cloud_spacing, 2, options.num_threads);
  WritePly(cloud, out / "train" / "cloud.ply");
  summary.cloud_points = cloud.positions.size();

  // Held-out views.
  if (options.query_views > 0) {
    const std::vector<Rigid3> query = QueryPoses(options.query_views, seed);
    std::vector<std::string> names;
    for (int i = 0; i < options.query_views; ++i)
      names.push_back(fmt::format("query_{:03d}.png", i));
    RenderViews(scene, camera, query, names, out / "query" / "images", options,
                "synth: query views");
    WritePosedCameras(PosedCameras(camera, names, query), out / "query" / "cameras_w2c.txt");
    summary.query_images = query.size();
  }

  // The hand-held video.
  const int frames = static_cast<int>(std::lround(options.video_seconds * options.fps));
  if (frames > 0) {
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
    summary.video_frames = static_cast<std::size_t>(frames);
  }
  summary.seconds_total =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

}  // namespace sextant::synth
