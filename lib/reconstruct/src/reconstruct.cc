#include "sextant/reconstruct/reconstruct.h"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <thread>

#include "sextant/core/atomic_file.h"
#include "sextant/core/error.h"
#include "sextant/core/intrinsics.h"
#include "sextant/core/progress.h"
#include "sextant/reconstruct/stages.h"
#include "sextant/reconstruct/subprocess.h"
#include "sextant/sfm/colmap.h"

namespace sextant::reconstruct {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr int kLogTailLines = 15;

std::string Absolute(const fs::path& path) {
  std::error_code error;
  const fs::path absolute = fs::absolute(path, error);
  return (error ? path : absolute).lexically_normal().string();
}

void CreateFolder(const fs::path& dir) {
  std::error_code error;
  fs::create_directories(dir, error);
  if (error) throw IoError("cannot create folder " + dir.string() + ": " + error.message());
}

void RemoveAll(const fs::path& path) {
  std::error_code error;
  fs::remove_all(path, error);
  if (error) throw IoError("cannot remove " + path.string() + ": " + error.message());
}

// Advances a progress bar by the lines of a growing log that hold `pattern` (COLMAP prints one
// per image), polled from a thread while the stage runs.
class LogProgress {
 public:
  LogProgress(const std::string& label, const fs::path& log, std::string pattern, std::size_t total,
              bool enabled)
      : bar_(label, total, enabled), log_(log), pattern_(std::move(pattern)) {
    if (enabled && !pattern_.empty()) thread_ = std::thread([this] { Poll(); });
  }
  ~LogProgress() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    bar_.Finish();
  }
  LogProgress(const LogProgress&) = delete;
  LogProgress& operator=(const LogProgress&) = delete;

 private:
  void Poll() {
    std::size_t seen = 0;
    while (!stop_) {
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
      std::ifstream in(log_);
      std::string line;
      std::size_t count = 0;
      while (std::getline(in, line)) count += line.find(pattern_) != std::string::npos;
      if (count > seen) bar_.Advance(count - seen);
      seen = std::max(seen, count);
    }
  }

  ProgressBar bar_;
  fs::path log_;
  std::string pattern_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

class Pipeline {
 public:
  Pipeline(const ReconstructOptions& options, ReconstructReport* report)
      : o_(options), report_(report), markers_(options.work), work_(options.work) {}

  // Runs `body` unless the stage is done with `arguments`; a stage that runs clears the
  // markers of every later one, whose input it has just replaced.
  void Stage(const std::string& name, const std::string& arguments,
             const std::function<void()>& body) {
    const std::size_t index = report_->stages.size();
    const std::string label = fmt::format("[{}/{}] {}", index + 1, kStages.size(), name);
    if (std::optional<double> seconds = markers_.Done(name, arguments)) {
      fmt::print(stderr, "reconstruct {}: done before ({:.1f} s), skipped ({})\n", label, *seconds,
                 markers_.MarkerPath(name).string());
      report_->stages.push_back({name, *seconds, true});
      return;
    }
    for (std::size_t i = index; i < kStages.size(); ++i) markers_.Clear(kStages[i]);
    fmt::print(stderr, "reconstruct {}...\n", label);
    const Clock::time_point start = Clock::now();
    body();
    const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
    markers_.MarkDone(name, arguments, seconds);
    fmt::print(stderr, "reconstruct {}: {:.1f} s\n", label, seconds);
    report_->stages.push_back({name, seconds, false});
  }

  // Runs COLMAP with its output in logs/<stage>.log; a failure names the log and shows its end.
  void Colmap(const std::string& stage, std::vector<std::string> arguments,
              const std::string& progress_pattern, std::size_t progress_total) {
    const fs::path log = work_ / "logs" / (stage + ".log");
    CreateFolder(log.parent_path());
    { std::ofstream truncate(log); }
    arguments.insert(arguments.begin(), colmap_.string());
    int code = 0;
    {
      LogProgress progress("reconstruct: colmap " + arguments[1], log, progress_pattern,
                           progress_total, o_.show_progress);
      // COLMAP's Qt build needs no display for these commands.
      code = RunProcess(arguments, log, {"QT_QPA_PLATFORM=offscreen"});
    }
    if (code != 0) {
      throw InputError(fmt::format("colmap {} failed (exit code {}); the end of its log {}:\n{}",
                                   arguments[1], code, log.string(),
                                   TailOfFile(log, kLogTailLines)));
    }
  }

  void set_colmap(fs::path colmap) { colmap_ = std::move(colmap); }

  static inline const std::vector<std::string> kStages = {"frames", "features", "matches",
                                                          "mapper"};

 private:
  const ReconstructOptions& o_;
  ReconstructReport* report_;
  StageMarkers markers_;
  fs::path work_;
  fs::path colmap_;
};

// The largest of COLMAP's models under sparse/ (most registered images).
Reconstruction LargestModel(const fs::path& sparse, std::size_t* models) {
  Reconstruction best;
  *models = 0;
  std::error_code error;
  for (fs::directory_iterator it(sparse, error), end; !error && it != end; it.increment(error)) {
    if (!it->is_directory()) continue;
    Reconstruction model = ReadColmap(it->path());
    ++*models;
    if (model.images.size() > best.images.size()) best = std::move(model);
  }
  return best;
}

nlohmann::json ReportJson(const ReconstructReport& r, const ReconstructOptions& o) {
  const ModelStatistics& s = r.statistics;
  nlohmann::json stages = nlohmann::json::array();
  for (const StageTime& t : r.stages) {
    stages.push_back({{"stage", t.stage}, {"seconds", t.seconds}, {"resumed", t.resumed}});
  }
  nlohmann::json j = {
      {"input", Absolute(o.input)},
      {"frames",
       {{"read", r.frames.read},
        {"unreadable", r.frames.unreadable},
        {"blurred", r.frames.blurred},
        {"redundant", r.frames.redundant},
        {"given", r.frames_given},
        {"every", o.frames.every}}},
      {"models", r.models},
      {"registered", r.registered},
      {"registered_fraction",
       r.frames_given > 0 ? static_cast<double>(r.registered) / static_cast<double>(r.frames_given)
                          : 0.0},
      {"points", s.points},
      {"observations", s.observations},
      {"track_length_mean", s.track_length_mean},
      {"track_length_median", s.track_length_median},
      {"reprojection_mean_px", s.reprojection_mean_px},
      {"reprojection_median_px", s.reprojection_median_px},
      {"intrinsics", o.intrinsics.empty() ? "estimated by COLMAP" : o.intrinsics},
      {"refine_intrinsics", o.refine_intrinsics || o.intrinsics.empty()},
      {"stages", stages},
      {"model", r.model_dir.string()},
      {"images", r.images_dir.string()},
  };
  if (r.alignment) {
    j["frame"] = {{"method", r.alignment->method},
                  {"matched", r.alignment->matched},
                  {"scale", r.alignment->scale},
                  {"rms_residual_m", r.alignment->rms_residual_m},
                  {"max_residual_m", r.alignment->max_residual_m},
                  {"rms_residual_deg", r.alignment->rms_residual_deg},
                  {"max_residual_deg", r.alignment->max_residual_deg},
                  {"pan_tilt_scale", r.alignment->pan_tilt_scale},
                  {"roll_scale", r.alignment->roll_scale},
                  {"turn_pairs", r.alignment->turn_pairs}};
  } else {
    j["frame"] = {{"method", "colmap"},
                  {"note", "COLMAP's arbitrary frame: unknown scale, origin and orientation"}};
  }
  return j;
}

std::string ReadmeText(const ReconstructReport& r) {
  std::string frame =
      r.alignment
          ? fmt::format(
                "The model is aligned by {} (scale {:.6g}; camera centres within {:.4f} m RMS,\n"
                "{:.4f} m at most, orientations within {:.3f} deg RMS, of the given ones over\n"
                "{} images): units are those of the given poses.\n",
                r.alignment->method, r.alignment->scale, r.alignment->rms_residual_m,
                r.alignment->max_residual_m, r.alignment->rms_residual_deg, r.alignment->matched)
          : std::string(
                "NOTE: the model is in COLMAP's arbitrary frame: its scale, origin and\n"
                "orientation are whatever the first image pair gave. Poses sextant computes in\n"
                "this map are in that frame, not in metres. Give --scale-from poses.txt (a TUM\n"
                "trajectory) or --scale-from distance:A,B,METRES to fix it.\n");
  return "sextant map reconstruct\n\n" + frame +
         "\nimages/    the selected frames (frames.txt lists where they came from)\n"
         "model/     the COLMAP model (binary), for sextant map build --sfm\n"
         "sparse/    COLMAP's mapper output (every model it made)\n"
         "logs/      COLMAP's output, one log per stage\n"
         "stages/    resume markers: a stage whose marker matches its arguments is skipped\n"
         "report.json  frame counts, model statistics, time per stage\n";
}

}  // namespace

void ReconstructOptions::Check() const {
  if (input.empty()) throw InputError("input: no video, list or folder given");
  if (work.empty()) throw InputError("work: no work folder given");
  frames.Check();
  if (!intrinsics.empty()) ParseIntrinsics(intrinsics);
  if (colmap.empty()) throw InputError("colmap: no program given");
  if (sequential_overlap < 1) {
    throw InputError(fmt::format("sequential_overlap must be >= 1, got {}", sequential_overlap));
  }
  if (min_registered < 3) throw InputError("min_registered must be >= 3");
  if (matcher != "sequential" && matcher != "exhaustive") {
    throw InputError("matcher: expected sequential or exhaustive, got '" + matcher + "'");
  }
  if (matcher == "exhaustive" && (loop_closure || !vocab_tree.empty())) {
    throw InputError("matcher: loop detection (loop_closure, vocab_tree) is sequential matching's");
  }
  std::error_code error;
  if (!vocab_tree.empty() && !fs::is_regular_file(vocab_tree, error)) {
    ThrowInputError(vocab_tree, "vocab_tree: no such file");
  }
  if (scale_from.starts_with("distance:")) {
    std::vector<std::string> parts;
    std::stringstream s(scale_from.substr(9));
    std::string part;
    while (std::getline(s, part, ',')) parts.push_back(part);
    double metres = 0;
    try {
      if (parts.size() == 3) metres = std::stod(parts[2]);
    } catch (const std::exception&) {
    }
    if (parts.size() != 3 || parts[0].empty() || parts[1].empty() || !(metres > 0) ||
        !std::isfinite(metres)) {
      throw InputError("scale_from: expected distance:IMAGE_A,IMAGE_B,METRES, got " + scale_from);
    }
  } else if (!scale_from.empty() && !fs::is_regular_file(scale_from, error)) {
    ThrowInputError(scale_from, "scale_from: no such file (a TUM trajectory, or distance:A,B,M)");
  }
}

ReconstructReport Reconstruct(const ReconstructOptions& o) {
  o.Check();
  const std::optional<fs::path> colmap = FindProgram(o.colmap);
  if (!colmap) {
    throw InputError("COLMAP not found: '" + o.colmap +
                     "' is not an executable in PATH; install Debian's package: "
                     "apt-get install colmap (or name the program with --colmap)");
  }
  const fs::path& work = o.work;
  CreateFolder(work);
  ReconstructReport report;
  report.images_dir = work / "images";
  report.model_dir = work / "model";
  // The final outputs go first, so that a run that fails leaves none from an earlier one.
  RemoveAll(report.model_dir);
  RemoveAll(work / "model.tmp");
  RemoveAll(work / "report.json");

  Pipeline pipeline(o, &report);
  pipeline.set_colmap(*colmap);
  const fs::path database = work / "database.db";
  const fs::path features_db = work / "features.db";
  const fs::path frame_list = work / "frames.txt";
  const std::string threads = std::to_string(o.threads);

  std::string arguments = fmt::format(
      "input {}\nevery {}\nmin_relative_sharpness {}\n"
      "min_difference {}",
      Absolute(o.input), o.frames.every, o.frames.min_relative_sharpness, o.frames.min_difference);
  pipeline.Stage("frames", arguments, [&] {
    const FrameSelection selection =
        SelectFrames(o.input, o.frames, report.images_dir, o.show_progress);
    WriteFrameList(selection.kept, frame_list);
    // The counts live in frames.json, for a resumed run's report.
    WriteFileAtomically(work / "frames.json", [&](std::ostream& out) {
      out << nlohmann::json{{"read", selection.read},
                            {"unreadable", selection.unreadable},
                            {"blurred", selection.blurred},
                            {"redundant", selection.redundant}}
                 .dump(2)
          << '\n';
    });
  });
  report.frames.kept = ReadFrameList(frame_list);
  {
    std::ifstream in(work / "frames.json");
    const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
    if (j.is_object()) {
      report.frames.read = j.value("read", std::size_t{0});
      report.frames.unreadable = j.value("unreadable", std::size_t{0});
      report.frames.blurred = j.value("blurred", std::size_t{0});
      report.frames.redundant = j.value("redundant", std::size_t{0});
    }
  }
  report.frames_given = report.frames.kept.size();

  const std::optional<Camera> given =
      o.intrinsics.empty() ? std::nullopt : std::optional(ParseIntrinsics(o.intrinsics));
  std::vector<std::string> camera_arguments = {"--ImageReader.single_camera", "1"};
  if (given) {
    const Camera& camera = *given;
    // The model goes to COLMAP as it is, in COLMAP's pixel convention (corner origin).
    std::string params;
    for (const double v : camera.ToColmapParams()) {
      params += fmt::format("{}{:.17g}", params.empty() ? "" : ",", v);
    }
    camera_arguments.insert(camera_arguments.end(), {"--ImageReader.camera_model",
                                                     std::string(CameraModelName(camera.model)),
                                                     "--ImageReader.camera_params", params});
  }
  for (const std::string& a : camera_arguments) arguments += "\n" + a;
  pipeline.Stage("features", arguments, [&] {
    RemoveAll(database);
    RemoveAll(features_db);
    std::vector<std::string> command = {"feature_extractor",
                                        "--database_path",
                                        features_db.string(),
                                        "--image_path",
                                        report.images_dir.string(),
                                        "--SiftExtraction.use_gpu",
                                        "0",
                                        "--SiftExtraction.num_threads",
                                        threads};
    command.insert(command.end(), camera_arguments.begin(), camera_arguments.end());
    pipeline.Colmap("features", command, "Processed file [", report.frames_given);
  });

  const bool sequential = o.matcher == "sequential";
  const fs::path own_vocab_tree = work / "vocab_tree.bin";
  const bool build_vocab_tree = sequential && o.loop_closure && o.vocab_tree.empty();
  std::vector<std::string> match_arguments;
  if (sequential) {
    match_arguments = {"--SequentialMatching.overlap", std::to_string(o.sequential_overlap)};
    if (!o.vocab_tree.empty() || build_vocab_tree) {
      match_arguments.insert(
          match_arguments.end(),
          {"--SequentialMatching.loop_detection", "1", "--SequentialMatching.vocab_tree_path",
           build_vocab_tree ? own_vocab_tree.string() : Absolute(o.vocab_tree)});
    }
  }
  arguments += "\n--matcher " + o.matcher;
  for (const std::string& a : match_arguments) arguments += "\n" + a;
  pipeline.Stage("matches", arguments, [&] {
    if (build_vocab_tree) {
      // About 40 descriptors per visual word (a 640x480 frame gives a few thousand), a small
      // branching factor so that small sets still make a tree of some depth.
      const std::size_t words = std::clamp<std::size_t>(report.frames_given * 40, 1024, 65536);
      pipeline.Colmap("vocab_tree",
                      {"vocab_tree_builder", "--database_path", features_db.string(),
                       "--vocab_tree_path", own_vocab_tree.string(), "--num_visual_words",
                       std::to_string(words), "--branching", "64"},
                      "=> ", 2);  // "=> Loaded ... descriptors", "=> Quantized ..."
    }
    // Matching starts again from the features alone, so that changed options replace, rather
    // than add to, the matches of an earlier run.
    std::error_code error;
    fs::copy_file(features_db, database, fs::copy_options::overwrite_existing, error);
    if (error) throw IoError("cannot copy " + features_db.string() + ": " + error.message());
    std::vector<std::string> command = {sequential ? "sequential_matcher" : "exhaustive_matcher",
                                        "--database_path",
                                        database.string(),
                                        "--SiftMatching.use_gpu",
                                        "0",
                                        "--SiftMatching.num_threads",
                                        threads};
    command.insert(command.end(), match_arguments.begin(), match_arguments.end());
    // COLMAP's exhaustive matcher works in blocks of 50 frames: one line per pair of blocks.
    const std::size_t blocks = (report.frames_given + 49) / 50;
    pipeline.Colmap("matches", command, sequential ? "Matching image [" : "Matching block [",
                    sequential ? report.frames_given : blocks * blocks);
  });

  std::vector<std::string> mapper_arguments;
  if (!o.intrinsics.empty() && !o.refine_intrinsics) {
    mapper_arguments = {"--Mapper.ba_refine_focal_length",    "0",
                        "--Mapper.ba_refine_principal_point", "0",
                        "--Mapper.ba_refine_extra_params",    "0"};
  }
  if (given) {
    // COLMAP's mapper calls a camera "bogus" when any distortion coefficient exceeds
    // max_extra_param (default 1) and then registers no image against it: a calibrated k3 of
    // 1.16 (TUM's Kinect) made every registration fail. The user's coefficients are what they
    // are; the bound is kept above them, with room for refinement.
    const Camera& camera = *given;
    double largest = 0;
    for (const double k : {camera.k1, camera.k2, camera.k3, camera.k4, camera.k5, camera.k6,
                           camera.p1, camera.p2, camera.sx1, camera.sy1}) {
      largest = std::max(largest, std::abs(k));
    }
    if (2 * largest > 1) {
      mapper_arguments.insert(mapper_arguments.end(),
                              {"--Mapper.max_extra_param", fmt::format("{:.17g}", 2 * largest)});
    }
  }
  for (const std::string& a : mapper_arguments) arguments += "\n" + a;
  const fs::path sparse = work / "sparse";
  pipeline.Stage("mapper", arguments, [&] {
    RemoveAll(sparse);
    CreateFolder(sparse);
    std::vector<std::string> command = {
        "mapper",        "--database_path",          database.string(),
        "--image_path",  report.images_dir.string(), "--output_path",
        sparse.string(), "--Mapper.num_threads",     threads};
    command.insert(command.end(), mapper_arguments.begin(), mapper_arguments.end());
    pipeline.Colmap("mapper", command, "Registering image #", report.frames_given);
  });

  // The model itself is cheap to make again from sparse/, so it always is: its outputs then
  // always match this run's --scale-from.
  const Clock::time_point start = Clock::now();
  Reconstruction model = LargestModel(sparse, &report.models);
  report.registered = model.images.size();
  if (report.registered < o.min_registered) {
    throw InputError(fmt::format(
        "COLMAP registered {} of {} frames (fewer than {}): too little overlap or texture, or "
        "wrong intrinsics; see {}",
        report.registered, report.frames_given, o.min_registered,
        (work / "logs" / "mapper.log").string()));
  }
  if (o.scale_from.starts_with("distance:")) {
    std::stringstream s(o.scale_from.substr(9));
    std::string a, b, metres;
    std::getline(s, a, ',');
    std::getline(s, b, ',');
    std::getline(s, metres);
    report.alignment = ScaleToDistance(a, b, std::stod(metres), &model);
  } else if (!o.scale_from.empty()) {
    report.alignment = AlignToTrajectory(o.scale_from, report.frames.kept, &model);
  }
  report.statistics = MeasureModel(model);
  CreateFolder(work / "model.tmp");
  WriteColmapBinary(model, work / "model.tmp");
  std::error_code error;
  fs::rename(work / "model.tmp", report.model_dir, error);
  if (error) throw IoError("cannot rename the model to " + report.model_dir.string());
  report.stages.push_back(
      {"model", std::chrono::duration<double>(Clock::now() - start).count(), false});

  WriteFileAtomically(work / "README.txt", [&](std::ostream& out) { out << ReadmeText(report); });
  WriteFileAtomically(work / "report.json",
                      [&](std::ostream& out) { out << ReportJson(report, o).dump(2) << '\n'; });
  return report;
}

}  // namespace sextant::reconstruct
