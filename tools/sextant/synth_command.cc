// `sextant synth`: the built-in desk scene, a synthetic capture with exact ground truth.
#include <spdlog/spdlog.h>

#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "command.h"
#include "sextant/calibration/board.h"
#include "sextant/core/atomic_file.h"
#include "sextant/core/error.h"
#include "sextant/core/intrinsics.h"
#include "sextant/synth/board.h"
#include "sextant/synth/dataset.h"
#include "sextant/synth/rig.h"

namespace sextant::cli {
namespace {

// Sheet pixels per board square: the printed edges stay sharp in every view.
constexpr int kSheetPixelsPerSquare = 40;

// `sextant synth --board`: views of a printed board for `sextant calibrate`, with the truth.
void WriteBoardViews(const std::string& board_text, synth::BoardViewsOptions options,
                     const std::filesystem::path& out, bool force) {
  const calibration::BoardSpec board = calibration::ParseBoardSpec(board_text);
  std::error_code error;
  if (!force && std::filesystem::is_directory(out, error) &&
      !std::filesystem::is_empty(out, error)) {
    ThrowInputError(out, "folder is not empty; pass --force to write over it");
  }
  options.sheet = calibration::DrawBoardSheet(board, kSheetPixelsPerSquare);
  options.texel = board.square / kSheetPixelsPerSquare;
  std::vector<Rigid3> poses;
  const std::vector<cv::Mat> images = synth::RenderBoardViews(options, &poses);
  std::filesystem::remove_all(out / "images", error);
  std::filesystem::create_directories(out / "images", error);
  if (error) throw IoError("cannot create folder " + (out / "images").string());
  nlohmann::json views = nlohmann::json::array();
  for (std::size_t i = 0; i < images.size(); ++i) {
    const std::string name = fmt::format("board_{:03}.png", i);
    synth::WritePng(images[i], out / "images" / name);
    const Eigen::Quaterniond& q = poses[i].rotation;
    const Eigen::Vector3d& t = poses[i].translation;
    views.push_back(
        {{"name", name}, {"cam_from_world", {q.w(), q.x(), q.y(), q.z(), t.x(), t.y(), t.z()}}});
  }
  const Camera& c = options.camera;
  const nlohmann::json truth = {{"board", board.ToString()},
                                {"image_size", {{"width", c.width}, {"height", c.height}}},
                                {"intrinsics", IntrinsicsFields(c)},
                                {"intrinsics_argument", FormatIntrinsics(c)},
                                {"views", views}};
  WriteFileAtomically(out / "truth.json", [&](std::ostream& o) { o << truth.dump(2) << "\n"; });
  spdlog::info("{}: {} board views in images/, the true intrinsics in truth.json", out.string(),
               images.size());
}

struct SynthArguments {
  synth::CaptureOptions capture;
  std::string out;
  bool no_progress = false;
  int width = 640, height = 480;
  double fx = 0, fy = 0, cx = 0, cy = 0, p1 = 0, p2 = 0;
  std::string intrinsics;
  std::string board;
  int board_views = 24;
  std::string rig;
  std::vector<std::string> rig_cover, rig_offset;
  // Given or not: the defaults of fx, fy, cx and cy follow the image size.
  CLI::Option *fx_option = nullptr, *fy_option = nullptr, *cx_option = nullptr,
              *cy_option = nullptr;
};

void AddSynthOptions(CLI::App* synth, SynthArguments* args) {
  synth::CaptureOptions* options = &args->capture;
  synth->add_option("--out", args->out, "folder to write (must be empty unless --force)")
      ->required();
  synth->add_option("--seed", options->scene.seed, "scene and trajectory seed (default 1)");
  synth->add_flag("--force", options->force,
                  "write into a non-empty folder (its train/, query/, video/ are replaced)");
  synth->add_option("--width", args->width, "image width (default 640)");
  synth->add_option("--height", args->height, "image height (default 480)");
  args->fx_option =
      synth->add_option("--fx", args->fx, "focal length in pixels (default 525 at 640)");
  args->fy_option = synth->add_option("--fy", args->fy, "focal length in pixels (default fx)");
  args->cx_option = synth->add_option("--cx", args->cx, "principal point (default (width-1)/2)");
  args->cy_option = synth->add_option("--cy", args->cy, "principal point (default (height-1)/2)");
  synth->add_option("--intrinsics", args->intrinsics,
                    "the camera in `sextant calibrate`'s form, any model (e.g. "
                    "fisheye:fx,fy,cx,cy,k1,k2,k3,k4); replaces --fx --fy --cx --cy --k1 --k2");
  synth->add_option("--k1", options->camera.k1, "radial distortion (OpenCV k1, default 0)");
  synth->add_option("--k2", options->camera.k2, "radial distortion (OpenCV k2, default 0)");
  synth->add_option("--p1", args->p1, "tangential distortion (OpenCV p1, --board only; default 0)");
  synth->add_option("--p2", args->p2, "tangential distortion (OpenCV p2, --board only; default 0)");
  synth->add_option("--board", args->board,
                    "instead of the desk capture, views of a printed board (calibrate's spec, "
                    "e.g. chessboard:9x6:0.025) into images/ with truth.json");
  synth->add_option("--board-views", args->board_views, "views of the board (default 24)");
  synth->add_option("--train-views", options->train_views, "training views (default 25)");
  synth->add_option("--query-views", options->query_views, "held-out views (default 8)");
  synth->add_option("--video-seconds", options->video_seconds,
                    "length of the video (default 10; 0: none)");
  synth->add_option("--fps", options->fps, "video frame rate (default 30)");
  synth->add_option("--noise", options->noise_sigma, "video sensor noise, grey levels (default 0)");
  synth->add_flag("--motion-blur", options->motion_blur, "motion blur in the video");
  synth->add_option("--turn-speed", options->turn_speed,
                    "the video's fast turns this many times faster (default 1: up to about 275 "
                    "deg/s; 2: 550)");
  synth->add_flag("--walls", options->scene.walls, "walls behind the table");
  synth->add_flag("--room", options->scene.room, "four walls around the table (a closed room)");
  synth->add_option("--rig", args->rig,
                    "a camera rig instead of the video, into rig/ (implies --room): tri (three "
                    "cameras 120 degrees apart), stereo (a forward pair, 0.12 m) or "
                    "'NAME:X,Y,Z,YAW,PITCH[,ROLL];...' (metres, degrees; docs/synth.md)");
  synth->add_option("--rig-train-sets", options->rig.train_sets,
                    "body poses around the table whose every camera's view joins train/ "
                    "(default 16)");
  synth->add_option("--rig-cover", args->rig_cover,
                    "CAM[:FROM_S]: that camera's frames black from FROM_S seconds (default 0), "
                    "a covered lens; repeatable");
  synth->add_option("--rig-offset", args->rig_offset,
                    "CAM:SECONDS: that camera rendered and stamped at t + SECONDS (out of sync); "
                    "repeatable");
  synth->add_option("--blocks", options->scene.num_blocks, "blocks on the table (default 36)");
  synth->add_option("--supersample", options->supersample, "n x n samples per pixel (default 3)");
  synth->add_option("--threads", options->num_threads, "worker threads (0 = one per core)");
  synth->add_flag("--no-progress", args->no_progress, "no progress bar");
}

// "CAM:SECONDS" items into `to`; a bare "CAM" takes `fallback` when there is one.
void ParseCameraValues(const std::vector<std::string>& items, const char* option,
                       const double* fallback, std::map<std::string, double>* to) {
  for (const std::string& item : items) {
    const std::size_t colon = item.find(':');
    const std::string name = item.substr(0, colon);
    bool valid = !name.empty() && (colon != std::string::npos || fallback);
    double value = fallback ? *fallback : 0;
    if (valid && colon != std::string::npos) {
      const std::string text = item.substr(colon + 1);
      std::size_t used = 0;
      try {
        value = std::stod(text, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      valid = used != 0 && used == text.size();
    }
    if (!valid) throw InputError(fmt::format("{} '{}': expected CAM:SECONDS", option, item));
    (*to)[name] = value;
  }
}

// The capture's options with the camera and rig the flags give.
synth::CaptureOptions CaptureOptionsFrom(const SynthArguments& args) {
  synth::CaptureOptions o = args.capture;
  o.show_progress = !args.no_progress;
  if (!args.rig.empty()) {
    o.rig.cameras = synth::ParseRig(args.rig);
    // Outward cameras must see texture.
    o.scene.room = true;
  } else if (!args.rig_cover.empty() || !args.rig_offset.empty()) {
    throw InputError("--rig-cover and --rig-offset need --rig");
  }
  const double from_start = 0;
  ParseCameraValues(args.rig_cover, "--rig-cover", &from_start, &o.rig.cover_from_s);
  ParseCameraValues(args.rig_offset, "--rig-offset", nullptr, &o.rig.offset_s);
  if (!args.intrinsics.empty()) {
    if (args.fx_option->count() || args.fy_option->count() || args.cx_option->count() ||
        args.cy_option->count() || args.capture.camera.k1 != 0 || args.capture.camera.k2 != 0 ||
        args.p1 != 0 || args.p2 != 0) {
      throw InputError(
          "--intrinsics gives the whole camera: drop --fx --fy --cx --cy --k1 --k2 "
          "--p1 --p2");
    }
    o.camera = ParseIntrinsics(args.intrinsics);
    o.camera.width = args.width;
    o.camera.height = args.height;
    return o;
  }
  o.camera = synth::DefaultCamera(args.width, args.height);
  o.camera.k1 = args.capture.camera.k1;
  o.camera.k2 = args.capture.camera.k2;
  if (o.camera.HasDistortion()) o.camera.model = CameraModel::kOpenCV;
  if (args.fx_option->count()) o.camera.fx = o.camera.fy = args.fx;
  if (args.fy_option->count()) o.camera.fy = args.fy;
  if (args.cx_option->count()) o.camera.cx = args.cx;
  if (args.cy_option->count()) o.camera.cy = args.cy;
  return o;
}

void RunBoardViews(const SynthArguments& args, const synth::CaptureOptions& o) {
  synth::BoardViewsOptions b;
  b.camera = o.camera;
  if (args.intrinsics.empty()) {
    b.camera.model = CameraModel::kOpenCV;
    b.camera.p1 = args.p1;
    b.camera.p2 = args.p2;
  }
  b.views = args.board_views;
  b.seed = o.scene.seed;
  b.supersample = o.supersample;
  b.num_threads = o.num_threads;
  b.show_progress = o.show_progress;
  WriteBoardViews(args.board, b, args.out, o.force);
}

void RunCapture(const SynthArguments& args, const synth::CaptureOptions& o) {
  if (args.p1 != 0 || args.p2 != 0) throw InputError("--p1 and --p2 need --board");
  if (o.camera.HasDistortion() || o.camera.IsFisheye()) {
    spdlog::info(
        "distortion: cameras_w2c.txt holds the pinhole part only; the COLMAP model has the {} "
        "camera",
        CameraModelName(o.camera.model));
  }
  synth::CaptureSummary s;
  try {
    s = synth::WriteCapture(o, args.out);
  } catch (const InputError& e) {
    std::error_code error;
    if (o.force || !std::filesystem::is_directory(args.out, error) ||
        std::filesystem::is_empty(args.out, error)) {
      throw;
    }
    throw InputError(std::string(e.what()) + "; pass --force to write over it");
  }
  spdlog::info(
      "{}: {} training views, {} query views, {} {}; {} points3D ({} "
      "observations), {} cloud points",
      args.out, s.train_images, s.query_images, s.video_frames,
      o.rig.enabled() ? fmt::format("frames from each of {} rig cameras", o.rig.cameras.size())
                      : "video frames",
      s.points3d, s.observations, s.cloud_points);
  spdlog::info("{:.2f} s per {}x{} frame ({}x{} samples per pixel), {:.1f} s in all",
               s.seconds_per_frame, o.camera.width, o.camera.height, o.supersample, o.supersample,
               s.seconds_total);
}

}  // namespace

void RegisterSynthCommands(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<SynthArguments>();
  CLI::App* synth = app.add_subcommand(
      "synth", "Render the built-in desk scene: training and query views, SfM model, video");
  AddSynthOptions(synth, args.get());
  OnRun(synth, exit_code, [args] {
    const synth::CaptureOptions o = CaptureOptionsFrom(*args);
    if (!args->board.empty()) return RunBoardViews(*args, o);
    RunCapture(*args, o);
  });
}

}  // namespace sextant::cli
