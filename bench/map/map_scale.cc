// How the tracker scales with the map: synthetic buildings of 1 to 100 rooms (10,000 keypoints on
// the walls of each, SIFT-like random descriptors, 8 training views per room), each measured for
//   - load (ReadMap, file in the page cache), index (the Localizer's KD-tree) and memory;
//   - global relocalization per frame (no prior) and its success rate;
//   - guided tracking per frame (a prior 2 cm / 0.5 deg off the truth), with the local map of the
//     nearest training views and with every keypoint projected;
// with OpenCV's FlannBasedMatcher (train, then 2-NN of the same queries) in the same run as the
// baseline of the index and the global matching.
//
//   bench_map_scale [--sizes 10000 100000 1000000] [--frames 20] [--json OUT] [--scratch DIR]
//                   [--keep-maps]
//
// Queries: up to 600 map keypoints in view, their descriptors with noise (sigma 8 per byte) and
// pixels with 0.5 px noise, plus 30 % random outliers. A frame is a success when the pose is
// within 5 cm and 1 degree of the truth.
#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <chrono>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <opencv2/features2d.hpp>
#include <random>

#include "sextant/core/atomic_file.h"
#include "sextant/features/sextant_sift.h"
#include "sextant/localize/localizer.h"
#include "sextant/map/map_file.h"

namespace sextant {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// Resident memory of this process, MiB (/proc/self/status VmRSS).
double ResidentMiB() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024;
  }
  return 0;
}

// A building of rooms, each 10 m x 10 m x 3 m with 10,000 keypoints on its walls, on a grid 12 m
// apart: a larger map is a larger building, as maps grow in practice, not a denser room. Eight
// training views per room, from its middle, observe the keypoints they see.
constexpr double kHalfSide = 5;
constexpr double kHeight = 3;
constexpr double kRoomPitch = 12;
constexpr std::size_t kPerRoom = 10000;
constexpr int kViewsPerRoom = 8;

Camera RoomCamera() { return {CameraModel::kPinhole, 640, 480, 525, 525, 319.5, 239.5}; }

std::size_t RoomCount(std::size_t size) { return (size + kPerRoom - 1) / kPerRoom; }

Eigen::Vector3d RoomOrigin(std::size_t room, std::size_t rooms) {
  const auto columns = static_cast<std::size_t>(std::ceil(std::sqrt(static_cast<double>(rooms))));
  return {kRoomPitch * static_cast<double>(room % columns),
          kRoomPitch * static_cast<double>(room / columns), 0};
}

// A camera at `centre` looking horizontally at `yaw`, pitched by `pitch`.
Rigid3 LookingFrom(const Eigen::Vector3d& centre, double yaw, double pitch) {
  const Eigen::Vector3d forward(std::cos(yaw) * std::cos(pitch), std::sin(yaw) * std::cos(pitch),
                                std::sin(pitch));
  const Eigen::Vector3d right = forward.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d down = forward.cross(right);
  Eigen::Matrix3d world_from_cam;
  world_from_cam << right, down, forward;
  return Rigid3{Eigen::Quaterniond(world_from_cam.transpose()),
                -(world_from_cam.transpose() * centre)};
}

// Where `cam_from_world` sees world point `p` in the image, if it does (0.5 m in front at least).
bool InView(const Rigid3& cam_from_world, const Eigen::Vector3d& p, Eigen::Vector2d* uv) {
  const Eigen::Vector3d c = cam_from_world * p;
  if (c.z() < 0.5) return false;
  *uv = RoomCamera().ImageFromCam(c);
  return uv->x() >= 0 && uv->y() >= 0 && uv->x() <= 639 && uv->y() <= 479;
}

// A SIFT-like descriptor: sparse non-negative bins, L2 norm about 512, bytes.
void RandomDescriptor(std::mt19937& rng, std::uint8_t* out) {
  std::normal_distribution<double> n(0, 1);
  double v[kDescriptorSize], norm2 = 0;
  for (double& x : v) {
    x = std::max(0.0, n(rng));
    x *= x;
    norm2 += x * x;
  }
  const double scale = 512 / std::sqrt(std::max(norm2, 1e-12));
  for (int i = 0; i < kDescriptorSize; ++i) {
    out[i] = static_cast<std::uint8_t>(std::clamp(std::lround(v[i] * scale), 0L, 255L));
  }
}

KeypointMap MakeBuildingMap(std::size_t size, std::mt19937& rng) {
  KeypointMap map;
  map.extractor = {"sextant-sift", kSextantSiftVersion,
                   "first_octave=0;layers=3;contrast=0.04;edge=10;sigma=1.6;descriptor=sift"};
  map.settings_json = "{}";
  const std::size_t rooms = RoomCount(size);
  for (std::size_t room = 0; room < rooms; ++room) {
    const Eigen::Vector3d middle = RoomOrigin(room, rooms) + Eigen::Vector3d(0, 0, 1.5);
    for (int v = 0; v < kViewsPerRoom; ++v) {
      const double yaw = 2 * M_PI * v / kViewsPerRoom;
      const Eigen::Vector3d centre =
          middle - 2.0 * Eigen::Vector3d(std::cos(yaw), std::sin(yaw), 0);  // back to a wall
      map.images.push_back(
          {fmt::format("room{}_{}.png", room, v), RoomCamera(), LookingFrom(centre, yaw, 0)});
    }
  }
  std::uniform_real_distribution<double> along(-kHalfSide, kHalfSide), up(0, kHeight);
  std::uniform_int_distribution<int> wall(0, 3);
  map.descriptor_offsets = {0};
  map.observation_offsets = {0};
  map.positions.reserve(size);
  map.descriptors.resize(size * kDescriptorSize);
  for (std::size_t i = 0; i < size; ++i) {
    const std::size_t room = i / kPerRoom;
    const double a = along(rng), z = up(rng);
    Eigen::Vector3d p;
    Eigen::Vector3f normal;
    switch (wall(rng)) {
      case 0:
        p = {kHalfSide, a, z}, normal = {-1, 0, 0};
        break;
      case 1:
        p = {-kHalfSide, a, z}, normal = {1, 0, 0};
        break;
      case 2:
        p = {a, kHalfSide, z}, normal = {0, -1, 0};
        break;
      default:
        p = {a, -kHalfSide, z}, normal = {0, 1, 0};
        break;
    }
    p += RoomOrigin(room, rooms);
    map.positions.push_back(p);
    map.normals.push_back(normal);
    int seen = 0;
    for (int v = 0; v < kViewsPerRoom; ++v) {
      const auto image = static_cast<std::uint32_t>(room * kViewsPerRoom + v);
      Eigen::Vector2d uv;
      if (!InView(map.images[image].cam_from_world, p, &uv)) continue;
      map.observations.push_back(
          {image, static_cast<float>(uv.x()), static_cast<float>(uv.y()), 4, 0});
      ++seen;
    }
    map.num_visible.push_back(static_cast<std::uint16_t>(seen));
    map.num_detected.push_back(static_cast<std::uint16_t>(seen));
    RandomDescriptor(rng, map.descriptors.data() + i * kDescriptorSize);
    map.descriptor_offsets.push_back(static_cast<std::uint32_t>(i + 1));
    map.observation_offsets.push_back(static_cast<std::uint32_t>(map.observations.size()));
  }
  map.points_in = size;
  map.observation_rms_px = 0.5;
  return map;
}

// A query keypoint at `uv` with descriptor `d` plus noise drawn from `byte`, clamped to bytes.
void AddNoisyKeypoint(const Eigen::Vector2d& uv, const std::uint8_t* d,
                      std::normal_distribution<double>& byte, std::mt19937& rng, Features* out) {
  out->keypoints.push_back({static_cast<float>(uv.x()), static_cast<float>(uv.y()), 4, 0, 1});
  for (int k = 0; k < kDescriptorSize; ++k) {
    out->descriptors.push_back(
        static_cast<std::uint8_t>(std::clamp(std::lround(d[k] + byte(rng)), 0L, 255L)));
  }
}

struct Query {
  Features features;
  Rigid3 truth;  // cam_from_world
};

// A camera in a random room, 1-2 m high, at most 3 m from the middle, with some yaw and pitch.
// The walls hide the other rooms: only the room's own keypoints are in view.
Query MakeQuery(const KeypointMap& map, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  const std::size_t rooms = RoomCount(map.size());
  const std::size_t room = std::uniform_int_distribution<std::size_t>(0, rooms - 1)(rng);
  const Eigen::Vector3d centre =
      RoomOrigin(room, rooms) + Eigen::Vector3d(std::uniform_real_distribution<double>(-3, 3)(rng),
                                                std::uniform_real_distribution<double>(-3, 3)(rng),
                                                1 + u(rng));
  Query q;
  q.truth = LookingFrom(centre, u(rng) * 2 * M_PI, (u(rng) - 0.5) * 0.3);
  std::vector<std::size_t> in_view;
  const std::size_t last = std::min(map.size(), (room + 1) * kPerRoom);
  for (std::size_t i = room * kPerRoom; i < last; ++i) {
    Eigen::Vector2d uv;
    if (InView(q.truth, map.positions[i], &uv)) in_view.push_back(i);
  }
  std::shuffle(in_view.begin(), in_view.end(), rng);
  in_view.resize(std::min<std::size_t>(in_view.size(), 600));
  std::normal_distribution<double> pixel(0, 0.5), byte(0, 8);
  auto add = [&](const Eigen::Vector2d& uv, const std::uint8_t* d) {
    AddNoisyKeypoint(uv, d, byte, rng, &q.features);
  };
  const Camera camera = RoomCamera();
  for (const std::size_t i : in_view) {
    const Eigen::Vector2d uv =
        camera.ImageFromCam(q.truth * map.positions[i]) + Eigen::Vector2d(pixel(rng), pixel(rng));
    add(uv, map.descriptors.data() + i * kDescriptorSize);
  }
  std::uint8_t outlier[kDescriptorSize];
  for (std::size_t k = 0; k < in_view.size() * 3 / 10; ++k) {
    RandomDescriptor(rng, outlier);
    add({u(rng) * 639, u(rng) * 479}, outlier);
  }
  return q;
}

bool Close(const Rigid3& pose, const Rigid3& truth) {
  return (pose.Centre() - truth.Centre()).norm() < 0.05 &&
         pose.rotation.angularDistance(truth.rotation) < M_PI / 180;
}

// A real map tiled: copies side by side on a grid, `pitch` metres apart, up to `size` keypoints
// (whole copies), each with its own training views. The copies repeat the same descriptors, so
// global matching cannot tell them apart (the ratio test rejects what every copy matches
// equally): relocalization is measured on the synthetic building only.
KeypointMap TileMap(const KeypointMap& base, std::size_t size, double* pitch) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (const Eigen::Vector3d& p : base.positions) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  for (const TrainingImage& im : base.images) {
    lo = lo.cwiseMin(im.cam_from_world.Centre());
    hi = hi.cwiseMax(im.cam_from_world.Centre());
  }
  *pitch = (hi - lo).head<2>().maxCoeff() + 10;
  const std::size_t copies = std::max<std::size_t>(1, size / base.size());
  const auto columns = static_cast<std::size_t>(std::ceil(std::sqrt(static_cast<double>(copies))));
  KeypointMap map = base;
  map.forest = {};
  map.images.clear();
  map.positions.clear();
  map.normals.clear();
  map.num_visible.clear();
  map.num_detected.clear();
  map.descriptors.clear();
  map.observations.clear();
  map.descriptor_offsets = {0};
  map.observation_offsets = {0};
  for (std::size_t c = 0; c < copies; ++c) {
    const Eigen::Vector3d offset(*pitch * static_cast<double>(c % columns),
                                 *pitch * static_cast<double>(c / columns), 0);
    const auto first_image = static_cast<std::uint32_t>(map.images.size());
    for (TrainingImage im : base.images) {
      // The world moved by +offset: x_cam = R (x - offset) + t.
      im.cam_from_world.translation -= im.cam_from_world.rotation * offset;
      map.images.push_back(im);
    }
    for (std::size_t i = 0; i < base.size(); ++i) {
      map.positions.push_back(base.positions[i] + offset);
      map.normals.push_back(base.normals[i]);
      map.num_visible.push_back(base.num_visible[i]);
      map.num_detected.push_back(base.num_detected[i]);
      for (std::uint32_t d = base.descriptor_offsets[i]; d < base.descriptor_offsets[i + 1]; ++d) {
        const std::uint8_t* row = base.descriptors.data() + std::size_t{d} * kDescriptorSize;
        map.descriptors.insert(map.descriptors.end(), row, row + kDescriptorSize);
      }
      map.descriptor_offsets.push_back(static_cast<std::uint32_t>(map.num_descriptors()));
      for (std::uint32_t o = base.observation_offsets[i]; o < base.observation_offsets[i + 1];
           ++o) {
        KeypointObservation obs = base.observations[o];
        obs.image_index += first_image;
        map.observations.push_back(obs);
      }
      map.observation_offsets.push_back(static_cast<std::uint32_t>(map.observations.size()));
    }
  }
  return map;
}

// A query of the tiled map: a training view of a random copy, the keypoints it observed at
// their projections (0.5 px noise) with their first descriptor (noise sigma 8), plus 30 %
// random outliers.
Query MakeTiledQuery(const KeypointMap& map, std::size_t images_per_copy, std::mt19937& rng) {
  const auto image = static_cast<std::uint32_t>(
      std::uniform_int_distribution<std::size_t>(0, map.images.size() - 1)(rng));
  Query q;
  q.truth = map.images[image].cam_from_world;
  const Camera& camera = map.images[image].camera;
  std::normal_distribution<double> pixel(0, 0.5), byte(0, 8);
  std::uniform_real_distribution<double> u(0, 1);
  auto add = [&](const Eigen::Vector2d& uv, const std::uint8_t* d) {
    AddNoisyKeypoint(uv, d, byte, rng, &q.features);
  };
  const std::size_t per_copy = map.size() / (map.images.size() / images_per_copy);
  const std::size_t copy_first = image / images_per_copy * per_copy;
  const std::size_t copy_last = copy_first + per_copy;
  std::size_t seen = 0;
  for (std::size_t i = copy_first; i < copy_last; ++i) {
    for (std::uint32_t o = map.observation_offsets[i]; o < map.observation_offsets[i + 1]; ++o) {
      if (map.observations[o].image_index != image) continue;
      const Eigen::Vector3d c = q.truth * map.positions[i];
      if (c.z() <= 0) continue;
      add(camera.ImageFromCam(c) + Eigen::Vector2d(pixel(rng), pixel(rng)),
          map.descriptors.data() + std::size_t{map.descriptor_offsets[i]} * kDescriptorSize);
      ++seen;
    }
  }
  std::uint8_t outlier[kDescriptorSize];
  for (std::size_t k = 0; k < seen * 3 / 10; ++k) {
    RandomDescriptor(rng, outlier);
    add({u(rng) * (camera.width - 1), u(rng) * (camera.height - 1)}, outlier);
  }
  return q;
}

// A prior 2 cm and 0.5 degree off, as a constant-velocity prediction would be.
Rigid3 PriorFor(const Rigid3& truth) {
  return Rigid3{Eigen::Quaterniond(Eigen::AngleAxisd(0.5 * M_PI / 180, Eigen::Vector3d::UnitY())),
                Eigen::Vector3d(0.02, 0, 0)} *
         truth;
}

struct SizeResult {
  std::size_t keypoints = 0;
  double file_mib = 0, load_ms = 0, index_ms = 0, memory_mib = 0;
  double forest_build_ms = 0;  // offline, in the map build (or on load for a map without one)
  double relocalize_ms = 0, guided_ms = 0;  // mean per frame
  int relocalized = 0, guided_ok = 0, frames = 0;
  double guided_projected = 0;  // map keypoints projected per guided matching, mean
  // Guided tracking that projects every keypoint of the map (guided_max_keypoints 0).
  double guided_all_ms = 0;
  int guided_all_ok = 0;
  double opencv_train_ms = 0, opencv_match_ms = 0;  // FlannBasedMatcher, mean per frame
};

// The map of one size and the queries of it.
struct Scene {
  std::string name;  // of the map file
  std::function<KeypointMap(std::size_t size, std::mt19937& rng)> make_map;
  std::function<Query(const KeypointMap& map, std::mt19937& rng)> make_query;
  std::function<Camera(const KeypointMap& map)> camera;
};

SizeResult Measure(const Scene& scene, std::size_t size, int frames,
                   const std::filesystem::path& scratch, bool keep, std::mt19937& rng) {
  SizeResult r;
  const std::filesystem::path file = scratch / fmt::format("{}_{}.smap", scene.name, size);
  std::vector<Query> queries;
  {
    KeypointMap made = scene.make_map(size, rng);
    r.keypoints = made.size();
    // As `sextant map build` does: the KD-trees go into the file.
    const auto build_start = Clock::now();
    made.forest = BuildDescriptorForest(made.descriptors.data(), made.num_descriptors(), {});
    r.forest_build_ms = MsSince(build_start);
    WriteMap(made, file);
    for (int f = 0; f < frames; ++f) queries.push_back(scene.make_query(made, rng));
  }
  r.file_mib = static_cast<double>(std::filesystem::file_size(file)) / (1 << 20);
  const double rss_before = ResidentMiB();
  auto start = Clock::now();
  auto map = std::make_shared<const KeypointMap>(ReadMap(file));
  r.load_ms = MsSince(start);
  LocalizerOptions options;
  options.extractor = ExtractorOptionsFromInfo(map->extractor);
  start = Clock::now();
  Localizer localizer(map, options);
  r.index_ms = MsSince(start);
  r.memory_mib = ResidentMiB() - rss_before;
  const Camera camera = scene.camera(*map);
  localizer.Reserve(2048, camera);
  for (const Query& q : queries) {
    start = Clock::now();
    const LocalizationResult global = localizer.LocalizeFeatures(q.features, camera, nullptr);
    r.relocalize_ms += MsSince(start);
    r.relocalized +=
        global.pose.verdict != PoseVerdict::kLost && Close(global.pose.cam_from_world, q.truth);
    const Rigid3 prior = PriorFor(q.truth);
    start = Clock::now();
    const LocalizationResult guided = localizer.LocalizeFeatures(q.features, camera, &prior);
    r.guided_ms += MsSince(start);
    r.guided_projected += static_cast<double>(localizer.matcher().guided_keypoints_projected());
    r.guided_ok += guided.mode == MatchingMode::kGuided &&
                   guided.pose.verdict != PoseVerdict::kLost &&
                   Close(guided.pose.cam_from_world, q.truth);
  }
  r.frames = frames;
  r.relocalize_ms /= frames;
  r.guided_ms /= frames;
  r.guided_projected /= frames;
  {
    LocalizerOptions all = options;
    all.matcher.index = MatcherIndex::kExact;  // guided matching only: no KD-tree to build
    all.matcher.guided_max_keypoints = 0;
    Localizer every(map, all);
    every.Reserve(2048, camera);
    for (const Query& q : queries) {
      const Rigid3 prior = PriorFor(q.truth);
      start = Clock::now();
      const LocalizationResult guided = every.LocalizeFeatures(q.features, camera, &prior);
      r.guided_all_ms += MsSince(start);
      r.guided_all_ok += guided.mode == MatchingMode::kGuided &&
                         guided.pose.verdict != PoseVerdict::kLost &&
                         Close(guided.pose.cam_from_world, q.truth);
    }
    r.guided_all_ms /= frames;
  }

  // Baseline: OpenCV's FlannBasedMatcher (randomised KD-trees, its defaults) on the same data.
  cv::Mat train(static_cast<int>(map->size()), kDescriptorSize, CV_32F);
  for (std::size_t i = 0; i < map->size(); ++i) {
    for (int j = 0; j < kDescriptorSize; ++j) {
      train.at<float>(static_cast<int>(i), j) = map->descriptors[i * kDescriptorSize + j];
    }
  }
  cv::FlannBasedMatcher flann;
  start = Clock::now();
  flann.add(train);
  flann.train();
  r.opencv_train_ms = MsSince(start);
  for (const Query& q : queries) {
    cv::Mat query(static_cast<int>(q.features.size()), kDescriptorSize, CV_32F);
    for (std::size_t i = 0; i < q.features.size(); ++i) {
      for (int j = 0; j < kDescriptorSize; ++j) {
        query.at<float>(static_cast<int>(i), j) = q.features.descriptors[i * kDescriptorSize + j];
      }
    }
    std::vector<std::vector<cv::DMatch>> knn;
    start = Clock::now();
    flann.knnMatch(query, knn, 2);
    r.opencv_match_ms += MsSince(start);
  }
  r.opencv_match_ms /= frames;
  if (!keep) std::filesystem::remove(file);
  return r;
}

}  // namespace
}  // namespace sextant

int main(int argc, char** argv) {
  using namespace sextant;
  CLI::App app{"bench_map_scale: load, index, relocalization and tracking against map size"};
  std::vector<std::size_t> sizes = {10000, 100000, 1000000};
  int frames = 20;
  std::filesystem::path json_path, scratch = std::filesystem::temp_directory_path();
  app.add_option("--sizes", sizes, "map sizes, keypoints");
  app.add_option("--frames", frames, "query frames per size")->check(CLI::Range(1, 1000));
  app.add_option("--scratch", scratch, "folder for the map files (removed after)");
  bool keep_maps = false;
  app.add_flag("--keep-maps", keep_maps, "keep the map files (building_<size>.smap)");
  app.add_option("--json", json_path, "write the results as JSON");
  std::filesystem::path tile;
  app.add_option("--tile", tile,
                 "a real map to tile up to each size instead of the synthetic building");
  CLI11_PARSE(app, argc, argv);
  std::mt19937 rng(7);
  Scene scene{"building", MakeBuildingMap, MakeQuery,
              [](const KeypointMap&) { return RoomCamera(); }};
  std::shared_ptr<KeypointMap> base;
  if (!tile.empty()) {
    base = std::make_shared<KeypointMap>(ReadMap(tile));
    const std::size_t images = base->images.size();
    scene.name = "tiled";
    scene.make_map = [base](std::size_t size, std::mt19937&) {
      double pitch = 0;
      return TileMap(*base, size, &pitch);
    };
    scene.make_query = [images](const KeypointMap& map, std::mt19937& g) {
      return MakeTiledQuery(map, images, g);
    };
    scene.camera = [](const KeypointMap& map) { return map.images[0].camera; };
    fmt::print("tiling {} ({} keypoints, {} training views)\n\n", tile.string(), base->size(),
               images);
  }
  fmt::print(
      "| keypoints | file MiB | load ms | index ms | memory MiB | KD-trees build ms (offline) | "
      "relocalization ms / frame | "
      "relocalized | guided ms / frame | guided ok | keypoints projected | guided, every keypoint "
      "ms / frame | ok | OpenCV FLANN train ms | OpenCV 2-NN ms / frame | load + index x OpenCV "
      "train "
      "|\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  nlohmann::json out = nlohmann::json::array();
  for (const std::size_t size : sizes) {
    const SizeResult r = Measure(scene, size, frames, scratch, keep_maps, rng);
    fmt::print(
        "| {} | {:.1f} | {:.1f} | {:.1f} | {:.0f} | {:.0f} | {:.2f} | {}/{} | {:.2f} | {}/{} | "
        "{:.0f} | {:.2f} | {}/{} | {:.1f} | {:.2f} | {:.2f} |\n",
        r.keypoints, r.file_mib, r.load_ms, r.index_ms, r.memory_mib, r.forest_build_ms,
        r.relocalize_ms, r.relocalized, r.frames, r.guided_ms, r.guided_ok, r.frames,
        r.guided_projected, r.guided_all_ms, r.guided_all_ok, r.frames, r.opencv_train_ms,
        r.opencv_match_ms, (r.load_ms + r.index_ms) / r.opencv_train_ms);
    std::fflush(stdout);
    out.push_back({{"keypoints", r.keypoints},
                   {"file_mib", r.file_mib},
                   {"load_ms", r.load_ms},
                   {"index_ms", r.index_ms},
                   {"memory_mib", r.memory_mib},
                   {"forest_build_ms", r.forest_build_ms},
                   {"relocalize_ms_per_frame", r.relocalize_ms},
                   {"relocalized", r.relocalized},
                   {"guided_ms_per_frame", r.guided_ms},
                   {"guided_ok", r.guided_ok},
                   {"guided_keypoints_projected", r.guided_projected},
                   {"guided_every_keypoint_ms_per_frame", r.guided_all_ms},
                   {"guided_every_keypoint_ok", r.guided_all_ok},
                   {"frames", r.frames},
                   {"opencv_flann_train_ms", r.opencv_train_ms},
                   {"opencv_knn_ms_per_frame", r.opencv_match_ms}});
  }
  if (!json_path.empty()) {
    WriteFileAtomically(json_path, [&](std::ostream& o) { o << out.dump(2) << "\n"; });
    fmt::print("\nwrote {}\n", json_path.string());
  }
  return 0;
}
