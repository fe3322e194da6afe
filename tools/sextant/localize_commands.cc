// `sextant locate` and `sextant eval`.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>

#include "command.h"
#include "sextant/core/atomic_file.h"
#include "sextant/core/error.h"
#include "sextant/core/intrinsics.h"
#include "sextant/evaluation/evaluate_run.h"
#include "sextant/evaluation/run_evaluation.h"
#include "sextant/experiment/paper_experiment.h"
#include "sextant/experiment/run_plots.h"
#include "sextant/image/gray_decoder.h"
#include "sextant/image/image_files.h"
#include "sextant/localize/frame_camera.h"
#include "sextant/localize/localizer.h"
#include "sextant/map/map_file.h"

namespace sextant::cli {
namespace {

// A folder (its images, sorted by name) or a text file with one image path per line (relative
// paths are relative to the list's folder).
std::vector<std::filesystem::path> ListImages(const std::filesystem::path& source) {
  std::vector<std::filesystem::path> images;
  std::error_code error;
  if (std::filesystem::is_directory(source, error)) {
    for (const auto& entry : std::filesystem::directory_iterator(source)) {
      if (entry.is_regular_file() && IsImageFile(entry.path())) images.push_back(entry.path());
    }
    std::sort(images.begin(), images.end());
    if (images.empty()) ThrowInputError(source, "no images in this folder");
    return images;
  }
  std::ifstream in(source);
  if (!in) ThrowInputError(source, "neither a folder nor a readable list of images");
  std::string line;
  while (std::getline(in, line)) {
    line.erase(0, line.find_first_not_of(" \t\r"));
    line.erase(line.find_last_not_of(" \t\r") + 1);
    if (line.empty() || line[0] == '#') continue;
    const std::filesystem::path p(line);
    images.push_back(p.is_absolute() ? p : source.parent_path() / p);
  }
  if (images.empty()) ThrowInputError(source, "the list names no images");
  return images;
}

nlohmann::json PoseJson(const Rigid3& pose) {
  const Eigen::Quaterniond& q = pose.rotation;
  return {
      q.w(), q.x(), q.y(), q.z(), pose.translation.x(), pose.translation.y(), pose.translation.z()};
}

struct LocateArguments {
  std::string map, images, intrinsics, out, json;
  bool rootsift = false, no_rematch = false;
  std::optional<int> first_octave;
};

void AddLocateOptions(CLI::App* locate, LocateArguments* args) {
  locate->add_option("--map", args->map, "map file")->required();
  locate->add_option("--images", args->images, "a folder of images or a file listing them")
      ->required();
  locate->add_option("--intrinsics", args->intrinsics,
                     "fx,fy,cx,cy[,k1,k2,p1,p2[,k3[,k4,k5,k6]]] or MODEL:params, e.g. "
                     "fisheye:fx,fy,cx,cy,k1,k2,k3,k4 (OpenCV pixels); default: the map's camera");
  locate->add_option("--out", args->out, "poses, COLMAP images.txt lines")->required();
  locate->add_option("--json", args->json, "per-image report (status, inliers, covariance, ms)");
  locate->add_flag("--rootsift", args->rootsift, "the map holds RootSIFT descriptors");
  locate->add_flag("--no-rematch", args->no_rematch,
                   "no re-matching with the found pose (to measure what it brings)");
  locate
      ->add_option("--first-octave", args->first_octave,
                   "sextant-sift: the query's first octave (default: the map's; 0 extracts as "
                   "sextantd does against a map built at -1)")
      ->check(CLI::Range(-1, 1));
}

LocalizerOptions LocateOptions(const KeypointMap& map, const LocateArguments& args) {
  LocalizerOptions options;
  options.extractor = ExtractorOptionsFromInfo(map.extractor);  // what the map was built with
  if (args.first_octave) options.extractor.sextant_sift.first_octave = *args.first_octave;
  if (args.rootsift) options.extractor.normalization = DescriptorNormalization::kRootSift;
  options.rematch = !args.no_rematch;
  return options;
}

// The --json report and the closing line, from the per-image entries.
void ReportLocate(const LocateArguments& args, const KeypointMap& map, const Localizer& localizer,
                  const nlohmann::json& report, int registered, std::size_t total) {
  if (!args.json.empty()) {
    const nlohmann::json j = {{"map", args.map},
                              {"map_error_rms_px", map.observation_rms_px},
                              {"max_rms_ok_px", localizer.pose_options().max_rms_ok_px},
                              {"images", report},
                              {"registered", registered},
                              {"total", total}};
    const std::string text = j.dump(2) + "\n";
    WriteFileAtomically(args.json, [&](std::ostream& out) { out << text; });
  }
  int ok = 0;
  for (const nlohmann::json& e : report) ok += e.value("status", "") == "ok";
  spdlog::info(
      "{} of {} images registered ({} ok, {} weak; ok needs an RMS error of at most "
      "{:.2f} px, the map's error level being {:.2f} px), poses in {}",
      registered, total, ok, registered - ok, localizer.pose_options().max_rms_ok_px,
      map.observation_rms_px, args.out);
}

void RegisterLocate(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<LocateArguments>();
  CLI::App* locate = app.add_subcommand("locate", "Localize images against a map");
  AddLocateOptions(locate, args.get());
  OnRun(locate, exit_code, [args] {
    auto map = std::make_shared<const KeypointMap>(ReadMap(args->map));
    if (map->images.empty()) ThrowInputError(args->map, "the map records no training camera");
    Localizer localizer(map, LocateOptions(*map, *args));
    const std::vector<std::filesystem::path> images = ListImages(args->images);

    GrayDecoder decoder;  // the same decoding as sextantd's
    std::vector<PoseEntry> poses;
    nlohmann::json report = nlohmann::json::array();
    int unreadable = 0, registered = 0;
    for (std::size_t i = 0; i < images.size(); ++i) {
      const std::string name = images[i].filename().string();
      nlohmann::json entry = {{"name", name}, {"path", images[i].string()}};
      cv::Mat gray;
      const char* why = "";
      cv::Size size;
      const DecodeStatus decoded = decoder.ReadFile(images[i].string(), 0, 0, &gray, &why, &size);
      if (decoded != DecodeStatus::kOk) {
        const std::string reason = DecodeFailureText(decoded, why, size);
        spdlog::error("{}: skipped: {}", images[i].string(), reason);
        entry["status"] = "error";
        entry["reason"] = reason;
        report.push_back(entry);
        ++unreadable;
        continue;
      }
      Camera camera;
      try {
        const std::optional<Camera> given =
            args->intrinsics.empty() ? std::nullopt
                                     : std::optional<Camera>(ParseIntrinsics(args->intrinsics));
        camera = FrameCamera(*map, given ? &*given : nullptr, gray.cols, gray.rows);
      } catch (const InputError& e) {
        ThrowInputError(images[i], std::string(e.what()) + " (--intrinsics)");
      }
      const LocalizationResult r = localizer.Localize(gray, camera);
      const bool ok = r.pose.verdict != PoseVerdict::kLost;
      entry["status"] = PoseVerdictName(r.pose.verdict);
      entry["mode"] = MatchingModeName(r.mode);
      if (!ok) entry["reason"] = r.failure;
      entry["keypoints"] = r.keypoints;
      entry["matches"] = r.matches;
      entry["inliers"] = r.pose.num_inliers;
      entry["rms_px"] = r.pose.rms_error_px;
      entry["ransac_iterations"] = r.pose.iterations;
      entry["timings_ms"] = {{"extraction", r.timings.extraction_ms},
                             {"matching", r.timings.matching_ms},
                             {"pose", r.timings.pose_ms}};
      if (ok) {
        ++registered;
        entry["cam_from_world"] = PoseJson(r.pose.cam_from_world);
        std::vector<double> covariance(r.pose.covariance.data(), r.pose.covariance.data() + 36);
        entry["covariance"] = covariance;
        poses.push_back({static_cast<std::uint32_t>(i + 1), r.pose.cam_from_world, 1, name});
      }
      spdlog::info("{}: {} ({} keypoints, {} matches, {} inliers, {:.2f} px rms, {:.0f} ms)", name,
                   PoseVerdictName(r.pose.verdict), r.keypoints, r.matches, r.pose.num_inliers,
                   r.pose.rms_error_px,
                   r.timings.extraction_ms + r.timings.matching_ms + r.timings.pose_ms);
      report.push_back(entry);
    }
    WritePoseList(poses, args->out);
    ReportLocate(*args, *map, localizer, report, registered, images.size());
    if (unreadable > 0) {
      throw InputError(fmt::format("{} image(s) could not be read (listed above)", unreadable));
    }
  });
}

struct EvalArguments {
  std::string poses, truth, report, json, baseline, baseline_name = "baseline", paper, out, frames,
                                                    plot;
  bool align = false, sensor_offset = false, no_progress = false;
  int repeats = 30;
};

// The sensor offset as a person reads it: the rotation's angle and the translation.
std::string DescribeOffset(const Rigid3& truth_from_estimated) {
  const Eigen::Vector3d& t = truth_from_estimated.translation;
  return fmt::format(
      "rotation {:.3f} deg, translation ({:.4f}, {:.4f}, {:.4f}) m",
      Eigen::AngleAxisd(truth_from_estimated.rotation).angle() * 180 / std::numbers::pi, t.x(),
      t.y(), t.z());
}

nlohmann::json OffsetJson(const Rigid3& truth_from_estimated) {
  const Eigen::Quaterniond& q = truth_from_estimated.rotation;
  const Eigen::Vector3d& t = truth_from_estimated.translation;
  return {{"truth_from_estimated",
           {{"qw", q.w()},
            {"qx", q.x()},
            {"qy", q.y()},
            {"qz", q.z()},
            {"tx", t.x()},
            {"ty", t.y()},
            {"tz", t.z()}}},
          {"rotation_deg", Eigen::AngleAxisd(q).angle() * 180 / std::numbers::pi},
          {"translation_m", t.norm()}};
}

nlohmann::json SummaryJson(const ErrorSummary& s, const std::vector<NamedPoseError>& errors) {
  nlohmann::json rows = nlohmann::json::array();
  for (const NamedPoseError& e : errors) {
    rows.push_back({{"name", e.name},
                    {"rotation_deg", e.error.rotation_deg},
                    {"translation_percent", 100 * e.error.translation_relative},
                    {"centre_m", e.error.centre_m}});
  }
  return {{"registered", s.registered},
          {"registration_rate", s.registration_rate},
          {"median_rotation_deg", s.median_rotation_deg},
          {"median_translation_percent", s.median_translation_percent},
          {"median_centre_m", s.median_centre_m},
          {"images", rows}};
}

// The options of `sextant eval`; `paper` and `poses` tell its two forms apart.
struct EvalOptions {
  CLI::Option* paper = nullptr;
  CLI::Option* poses = nullptr;
};

EvalOptions AddEvalOptions(CLI::App* eval, EvalArguments* args) {
  auto* poses = eval->add_option("--poses", args->poses,
                                 "poses from `sextant locate --out`, or a TUM trajectory");
  auto* truth_option = eval->add_option("--truth", args->truth,
                                        "ground truth: cameras_w2c.txt, or a TUM trajectory "
                                        "(groundtruth.txt) with --poses from `sextant echo --tum`");
  auto* paper = eval->add_option("--paper", args->paper,
                                 "run the paper's experiment on a data set folder (images/, "
                                 "cameras_w2c.txt, colmap/) instead");
  eval->add_option("--out", args->out, "with --paper: folder for the table, plots and overlays")
      ->needs(paper);
  eval->add_option("--repeats", args->repeats, "with --paper: estimates per query (default 30)")
      ->needs(paper);
  eval->add_flag("--no-progress", args->no_progress, "no progress bar");
  poses->needs(truth_option);
  truth_option->needs(poses);
  poses->excludes(paper);
  truth_option->excludes(paper);
  eval->add_option("--frames", args->frames,
                   "the run's frames (rgb.txt or an image list): registration counts against them");
  eval->add_option("--report", args->report,
                   "the locate JSON report: the images queried, for the registration rate");
  eval->add_option("--baseline", args->baseline,
                   "another tool's poses, same form (tools/colmap_register_queries), side by side");
  eval->add_option("--baseline-name", args->baseline_name, "the other tool's name in the table");
  auto* align =
      eval->add_flag("--align", args->align, "Sim(3)-align the estimates to the truth first");
  eval->add_flag("--sensor-offset", args->sensor_offset,
                 "with --align: also remove a fixed pose between the tracked camera and the "
                 "sensor the truth was measured on (a depth camera, motion-capture markers), "
                 "estimated from all the poses, and print it")
      ->needs(align);
  eval->add_option("--json", args->json, "write the metrics as JSON");
  eval->add_option("--plot", args->plot,
                   "folder for the run's picture: trajectories seen from above, rotation and "
                   "centre error over time with the lost frames (PNG, SVG, JSON)");
  return {paper, poses};
}

void RunPaper(const EvalArguments& args) {
  PaperExperimentOptions o;
  o.repeats = args.repeats;
  o.show_progress = !args.no_progress;
  const std::filesystem::path out =
      args.out.empty()
          ? std::filesystem::path(std::filesystem::path(args.paper).filename().string() + "_paper")
          : std::filesystem::path(args.out);
  fmt::print("{}", RunPaperExperiment(args.paper, out, o));
  spdlog::info("table, plots (Fig. 8) and overlays (Fig. 9) in {}", out.string());
}

// One row per pose with a truth, the baseline's errors beside ours.
void PrintErrorTable(const RunEvaluation& run, const std::string& other) {
  std::map<std::string, const NamedPoseError*> theirs_by_name;
  if (run.baseline) {
    for (const NamedPoseError& e : run.baseline->errors.errors) theirs_by_name[e.name] = &e;
  }
  const bool compare = run.baseline.has_value();
  fmt::print("| image | rotation (deg) | eq. 3 (%) | centre (m) |{}\n",
             compare ? fmt::format(" {0} rotation | {0} eq. 3 | {0} centre |", other) : "");
  fmt::print("|---|---|---|---|{}\n", compare ? "---|---|---|" : "");
  for (const NamedPoseError& e : run.ours.errors.errors) {
    std::string extra;
    if (compare) {
      const auto it = theirs_by_name.find(e.name);
      extra = it == theirs_by_name.end()
                  ? " not registered | | |"
                  : fmt::format(" {:.4f} | {:.4f} | {:.4f} |", it->second->error.rotation_deg,
                                100 * it->second->error.translation_relative,
                                it->second->error.centre_m);
    }
    fmt::print("| {} | {:.4f} | {:.4f} | {:.4f} |{}\n", e.name, e.error.rotation_deg,
               100 * e.error.translation_relative, e.error.centre_m, extra);
  }
}

void PrintSummary(const std::string& who, const EvaluatedRun& r, const RunEvaluation& run) {
  const ErrorSummary& s = r.summary;
  const std::vector<std::string>& missing = r.errors.without_truth;
  const std::string count =
      run.frames_known
          ? fmt::format("registered {}/{} ({:.0f}%)", s.registered, run.queried,
                        100 * s.registration_rate)
          : fmt::format("{} poses (give --frames for the share of frames tracked)", s.registered);
  const std::string alignment =
      run.aligned
          ? fmt::format(" (after Sim(3) alignment, scale {:.6f}{})", r.errors.alignment.scale,
                        r.errors.sensor_offset
                            ? ", and the sensor offset: " + DescribeOffset(*r.errors.sensor_offset)
                            : "")
          : "";
  const std::string errors =
      s.registered == missing.size()
          ? "no pose to compare with the truth"
          : fmt::format(
                "median rotation {:.4f} deg, median eq. 3 {:.4f} %, median centre error "
                "{:.4f} m{}",
                s.median_rotation_deg, s.median_translation_percent, s.median_centre_m, alignment);
  fmt::print("{}: {}; {}{}\n", who, count, errors,
             missing.empty() ? ""
                             : fmt::format("; {} pose(s) without ground truth (not in the "
                                           "errors), first: {}",
                                           missing.size(), missing.front()));
}

nlohmann::json EvalJson(const RunEvaluation& run, const std::string& other) {
  nlohmann::json j = SummaryJson(run.ours.summary, run.ours.errors.errors);
  j["queried"] = run.queried;
  j["frames_known"] = run.frames_known;
  j["without_truth"] = run.ours.errors.without_truth;
  j["aligned"] = run.aligned;
  if (run.ours.errors.sensor_offset)
    j["sensor_offset"] = OffsetJson(*run.ours.errors.sensor_offset);
  if (run.baseline) {
    j["baseline"] = SummaryJson(run.baseline->summary, run.baseline->errors.errors);
    if (run.baseline->errors.sensor_offset) {
      j["baseline"]["sensor_offset"] = OffsetJson(*run.baseline->errors.sensor_offset);
    }
    j["baseline_name"] = other;
  }
  return j;
}

void RunEval(const EvalArguments& args) {
  RunEvaluationOptions o;
  o.poses = args.poses;
  o.truth = args.truth;
  o.baseline = args.baseline;
  o.frames = args.frames;
  o.report = args.report;
  o.align = args.align;
  o.sensor_offset = args.sensor_offset;
  const RunEvaluation run = EvaluateRun(o);
  PrintErrorTable(run, args.baseline_name);
  fmt::print("\n");
  PrintSummary("sextant", run.ours, run);
  if (run.baseline) PrintSummary(args.baseline_name, *run.baseline, run);
  // A tracker's gaps, against the frames it was given.
  std::optional<TrackingGap> gap;
  if (run.frames_known) {
    gap = LongestTrackingGap(RunFramesOf(run));
    fmt::print("longest gap without a pose: {:.3f} s ({} frame(s) lost, from {:.3f} to {:.3f})\n",
               gap->seconds, gap->lost, gap->from, gap->to);
  }
  if (!args.plot.empty()) {
    const std::vector<FrameEntry> frames = RunFrameList(run);
    const bool has_time = !frames.empty() && frames.front().has_time;
    WriteRunPlots(RunFramesOf(run), std::filesystem::path(args.poses).filename().string(),
                  has_time ? "time (s)" : "image (in list order)", args.plot);
    spdlog::info("plots (trajectory, rotation_error, centre_error) in {}", args.plot);
  }
  if (!args.json.empty()) {
    nlohmann::json j = EvalJson(run, args.baseline_name);
    if (gap) {
      j["longest_gap"] = {
          {"seconds", gap->seconds}, {"lost", gap->lost}, {"from", gap->from}, {"to", gap->to}};
    }
    const std::string text = j.dump(2) + "\n";
    WriteFileAtomically(args.json, [&](std::ostream& out) { out << text; });
  }
}

void RegisterEval(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<EvalArguments>();
  CLI::App* eval = app.add_subcommand("eval", "Compare estimated poses with ground truth");
  const EvalOptions options = AddEvalOptions(eval, args.get());
  OnRun(eval, exit_code, [args, options] {
    if (options.paper->count() > 0) return RunPaper(*args);
    if (options.poses->count() == 0) throw CLI::RequiredError("--poses and --truth, or --paper");
    RunEval(*args);
  });
}

}  // namespace

void RegisterLocalizeCommands(CLI::App& app, int* exit_code) {
  RegisterLocate(app, exit_code);
  RegisterEval(app, exit_code);
}

}  // namespace sextant::cli
