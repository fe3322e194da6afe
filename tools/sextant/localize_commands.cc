// `sextant locate` and `sextant eval`.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <sstream>

#include "command.h"
#include "sextant/core/atomic_file.h"
#include "sextant/core/error.h"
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

// "fx,fy,cx,cy[,k1,k2,p1,p2]" in Sextant's (OpenCV's) pixel convention.
Camera ParseIntrinsics(const std::string& text, int width, int height) {
  std::vector<double> values;
  std::stringstream s(text);
  std::string item;
  while (std::getline(s, item, ',')) {
    std::size_t used = 0;
    double v = 0;
    try {
      v = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != item.size() || !std::isfinite(v)) {
      throw InputError(fmt::format("--intrinsics: '{}' is not a number", item));
    }
    values.push_back(v);
  }
  if (values.size() != 4 && values.size() != 8) {
    throw InputError(
        fmt::format("--intrinsics: expected fx,fy,cx,cy or fx,fy,cx,cy,k1,k2,p1,p2, "
                    "got {} values",
                    values.size()));
  }
  if (values.size() == 4) values.resize(8, 0.0);
  return CameraFromIntrinsics(values[0], values[1], values[2], values[3], values[4], values[5],
                              values[6], values[7], width, height);
}

nlohmann::json PoseJson(const Rigid3& pose) {
  const Eigen::Quaterniond& q = pose.rotation;
  return {
      q.w(), q.x(), q.y(), q.z(), pose.translation.x(), pose.translation.y(), pose.translation.z()};
}

struct LocateArguments {
  std::string map, images, intrinsics, out, json;
  bool rootsift = false, no_rematch = false;
};

void RegisterLocate(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<LocateArguments>();
  CLI::App* locate = app.add_subcommand("locate", "Localize images against a map");
  locate->add_option("--map", args->map, "map file")->required();
  locate->add_option("--images", args->images, "a folder of images or a file listing them")
      ->required();
  locate->add_option("--intrinsics", args->intrinsics,
                     "fx,fy,cx,cy[,k1,k2,p1,p2] (OpenCV pixels); default: the map's camera");
  locate->add_option("--out", args->out, "poses, COLMAP images.txt lines")->required();
  locate->add_option("--json", args->json, "per-image report (status, inliers, covariance, ms)");
  locate->add_flag("--rootsift", args->rootsift, "the map holds RootSIFT descriptors");
  locate->add_flag("--no-rematch", args->no_rematch,
                   "no re-matching with the found pose (to measure what it brings)");
  OnRun(locate, exit_code, [args] {
    auto map = std::make_shared<const KeypointMap>(ReadMap(args->map));
    if (map->images.empty()) ThrowInputError(args->map, "the map records no training camera");
    LocalizerOptions options;
    options.extractor = ExtractorOptionsFromInfo(map->extractor);  // what the map was built with
    if (args->rootsift) options.extractor.normalization = DescriptorNormalization::kRootSift;
    options.rematch = !args->no_rematch;
    Localizer localizer(map, options);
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
            args->intrinsics.empty()
                ? std::nullopt
                : std::optional<Camera>(ParseIntrinsics(args->intrinsics, gray.cols, gray.rows));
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
    if (!args->json.empty()) {
      const nlohmann::json j = {{"map", args->map},
                                {"map_error_rms_px", map->observation_rms_px},
                                {"max_rms_ok_px", localizer.pose_options().max_rms_ok_px},
                                {"images", report},
                                {"registered", registered},
                                {"total", images.size()}};
      const std::string text = j.dump(2) + "\n";
      WriteFileAtomically(args->json, [&](std::ostream& out) { out << text; });
    }
    int ok = 0;
    for (const nlohmann::json& e : report) ok += e.value("status", "") == "ok";
    spdlog::info(
        "{} of {} images registered ({} ok, {} weak; ok needs an RMS error of at most "
        "{:.2f} px, the map's error level being {:.2f} px), poses in {}",
        registered, images.size(), ok, registered - ok, localizer.pose_options().max_rms_ok_px,
        map->observation_rms_px, args->out);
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

void RegisterEval(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<EvalArguments>();
  CLI::App* eval = app.add_subcommand("eval", "Compare estimated poses with ground truth");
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
                   "the frames the run was given (rgb.txt or a list of images): registration is "
                   "counted against them");
  eval->add_option("--report", args->report,
                   "the locate JSON report: which images were queried (for the registration "
                   "rate)");
  eval->add_option("--baseline", args->baseline,
                   "poses of another tool in the same form (tools/colmap_register_queries), "
                   "printed side by side");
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
  OnRun(eval, exit_code, [args, paper, poses] {
    if (paper->count() > 0) {
      PaperExperimentOptions o;
      o.repeats = args->repeats;
      o.show_progress = !args->no_progress;
      const std::filesystem::path out =
          args->out.empty() ? std::filesystem::path(
                                  std::filesystem::path(args->paper).filename().string() + "_paper")
                            : std::filesystem::path(args->out);
      fmt::print("{}", RunPaperExperiment(args->paper, out, o));
      spdlog::info("table, plots (Fig. 8) and overlays (Fig. 9) in {}", out.string());
      return;
    }
    if (poses->count() == 0) throw CLI::RequiredError("--poses and --truth, or --paper");
    // Truth and poses either by image name (cameras_w2c.txt, images.txt lines) or by time
    // (TUM trajectories: groundtruth.txt, `sextant echo --tum`); timed ones become named ones.
    const bool timed = LooksLikeTumTrajectory(args->truth);
    std::vector<PosedCamera> truth;
    std::vector<PoseEntry> our_poses, baseline_poses;
    std::vector<double> our_times;       // timed: each pose's timestamp
    std::vector<TimedPose> truth_timed;  // timed: the truth, in the order of `truth`
    if (timed) {
      truth_timed = ReadTumTrajectory(args->truth);
      for (const TimedPose& t : truth_timed) {
        truth.push_back({fmt::format("{:.6f}", t.timestamp), Camera{}, t.cam_from_world});
      }
      std::vector<std::string> truth_names;
      for (const PosedCamera& c : truth) truth_names.push_back(c.name);
      auto named = [&](const std::string& path, std::vector<double>* times) {
        if (HasNoDataLines(path)) return std::vector<PoseEntry>{};  // nothing tracked
        if (!LooksLikeTumTrajectory(path)) {
          ThrowInputError(path,
                          "the truth is a TUM trajectory, so the poses must be one too "
                          "(timestamp tx ty tz qx qy qz qw)");
        }
        const std::vector<TimedPose> estimates = ReadTumTrajectory(path);
        for (const TimedPose& e : estimates) times->push_back(e.timestamp);
        return NamePosesByTime(estimates, truth_timed, truth_names, 0.02);
      };
      our_poses = named(args->poses, &our_times);
      std::vector<double> baseline_times;
      if (!args->baseline.empty()) baseline_poses = named(args->baseline, &baseline_times);
    } else {
      truth = ReadPosedCameras(args->truth);
      auto read = [](const std::string& path) {
        return HasNoDataLines(path) ? std::vector<PoseEntry>{} : ReadPoseList(path);
      };
      our_poses = read(args->poses);
      if (!args->baseline.empty()) baseline_poses = read(args->baseline);
    }
    std::map<std::string, Rigid3> truth_by_name;
    for (const PosedCamera& c : truth) truth_by_name[c.name] = c.cam_from_world;
    // What registration is counted against: the frames given, the locate report's images, or
    // else the truth's entries when they name images (a timed truth is sampled at its own rate,
    // so then only the poses themselves are counted).
    std::size_t queried = timed ? our_poses.size() : truth.size();
    bool frames_known = !timed;
    std::vector<FrameEntry> frame_list;
    if (!args->frames.empty()) {
      frame_list = ReadFrameList(args->frames);
      queried = frame_list.size();
      frames_known = true;
    } else if (!args->report.empty()) {
      frames_known = true;
      std::ifstream in(args->report);
      if (!in) ThrowInputError(args->report, "cannot open report");
      try {
        queried = nlohmann::json::parse(in).at("images").size();
      } catch (const nlohmann::json::exception& e) {
        ThrowInputError(args->report, fmt::format("not a locate report: {}", e.what()));
      }
    }
    const PoseListErrors ours =
        EvaluatePoseList(our_poses, truth_by_name, args->align, args->sensor_offset);
    PoseListErrors theirs;
    std::map<std::string, const NamedPoseError*> theirs_by_name;
    if (!args->baseline.empty()) {
      theirs = EvaluatePoseList(baseline_poses, truth_by_name, args->align, args->sensor_offset);
      for (const NamedPoseError& e : theirs.errors) theirs_by_name[e.name] = &e;
    }
    const bool compare = !args->baseline.empty();
    const std::string& other = args->baseline_name;
    fmt::print("| image | rotation (deg) | eq. 3 (%) | centre (m) |{}\n",
               compare ? fmt::format(" {0} rotation | {0} eq. 3 | {0} centre |", other) : "");
    fmt::print("|---|---|---|---|{}\n", compare ? "---|---|---|" : "");
    for (const NamedPoseError& e : ours.errors) {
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
    auto print_summary = [&](const std::string& who, const ErrorSummary& s,
                             const PoseListErrors& errors_of) {
      const std::vector<std::string>& missing = errors_of.without_truth;
      const std::string count =
          frames_known ? fmt::format("registered {}/{} ({:.0f}%)", s.registered, queried,
                                     100 * s.registration_rate)
                       : fmt::format("{} poses (give --frames for the share of frames tracked)",
                                     s.registered);
      const std::string errors =
          s.registered == missing.size()
              ? "no pose to compare with the truth"
              : fmt::format(
                    "median rotation {:.4f} deg, median eq. 3 {:.4f} %, median centre error "
                    "{:.4f} m{}",
                    s.median_rotation_deg, s.median_translation_percent, s.median_centre_m,
                    args->align ? fmt::format(" (after Sim(3) alignment, scale {:.6f}{})",
                                              errors_of.alignment.scale,
                                              errors_of.sensor_offset
                                                  ? ", and the sensor offset: " +
                                                        DescribeOffset(*errors_of.sensor_offset)
                                                  : "")
                                : "");
      fmt::print("{}: {}; {}{}\n", who, count, errors,
                 missing.empty() ? ""
                                 : fmt::format("; {} pose(s) without ground truth (not in the "
                                               "errors), first: {}",
                                               missing.size(), missing.front()));
    };
    const ErrorSummary our_summary = SummarizeErrors(ours.errors, our_poses.size(), queried);
    fmt::print("\n");
    print_summary("sextant", our_summary, ours);
    ErrorSummary their_summary;
    if (compare) {
      their_summary = SummarizeErrors(theirs.errors, baseline_poses.size(), queried);
      print_summary(other, their_summary, theirs);
    }
    if (!args->plot.empty()) {
      std::map<std::string, const NamedPoseError*> errors_by_name;
      for (const NamedPoseError& e : ours.errors) errors_by_name[e.name] = &e;
      // The frames in time order: the list given, else the poses themselves.
      if (frame_list.empty()) {
        for (std::size_t i = 0; i < our_poses.size(); ++i) {
          frame_list.push_back(
              {timed ? our_times[i] : static_cast<double>(i), our_poses[i].name, timed});
        }
      }
      std::map<std::string, const PoseEntry*> pose_by_name;
      for (const PoseEntry& p : our_poses) pose_by_name[p.name] = &p;
      std::vector<TimedPose> estimates, frame_times;
      for (std::size_t i = 0; i < our_poses.size() && timed; ++i) {
        estimates.push_back({our_times[i], our_poses[i].cam_from_world});
      }
      for (const FrameEntry& f : frame_list) frame_times.push_back({f.time, Rigid3{}});
      // Timed: a frame's pose is the one within 5 ms of its time (echo --tum keeps the frame's
      // own stamp); by name otherwise.
      const std::vector<int> pose_of =
          timed ? AssociateByTime(frame_times, estimates, 0.005) : std::vector<int>{};
      const std::vector<int> truth_of_frame =
          timed ? AssociateByTime(frame_times, truth_timed, 0.02) : std::vector<int>{};
      std::vector<RunFrame> rows;
      for (std::size_t i = 0; i < frame_list.size(); ++i) {
        RunFrame row;
        row.time = frame_list[i].time;
        const PoseEntry* pose = nullptr;
        if (timed) {
          if (pose_of[i] >= 0) pose = &our_poses[static_cast<std::size_t>(pose_of[i])];
        } else if (const auto it = pose_by_name.find(frame_list[i].name);
                   it != pose_by_name.end()) {
          pose = it->second;
        }
        const Rigid3* truth_of = nullptr;
        if (timed) {
          if (truth_of_frame[i] >= 0)
            truth_of = &truth[static_cast<std::size_t>(truth_of_frame[i])].cam_from_world;
        } else if (const auto it = truth_by_name.find(frame_list[i].name);
                   it != truth_by_name.end()) {
          truth_of = &it->second;
        }
        if (pose != nullptr) {
          row.posed = true;
          row.estimated_centre =
              (args->align ? ours.Aligned(pose->cam_from_world) : pose->cam_from_world).Centre();
          if (const auto e = errors_by_name.find(pose->name); e != errors_by_name.end()) {
            row.rotation_error_deg = e->second->error.rotation_deg;
            row.centre_error_m = e->second->error.centre_m;
          }
        }
        if (truth_of != nullptr) {
          row.has_truth = true;
          row.true_centre = truth_of->Centre();
        }
        rows.push_back(row);
      }
      WriteRunPlots(rows, std::filesystem::path(args->poses).filename().string(),
                    frame_list.front().has_time ? "time (s)" : "image (in list order)", args->plot);
      spdlog::info("plots (trajectory, rotation_error, centre_error) in {}", args->plot);
    }
    if (!args->json.empty()) {
      nlohmann::json j = SummaryJson(our_summary, ours.errors);
      j["queried"] = queried;
      j["frames_known"] = frames_known;
      j["without_truth"] = ours.without_truth;
      j["aligned"] = args->align;
      if (ours.sensor_offset) j["sensor_offset"] = OffsetJson(*ours.sensor_offset);
      if (compare) {
        j["baseline"] = SummaryJson(their_summary, theirs.errors);
        if (theirs.sensor_offset)
          j["baseline"]["sensor_offset"] = OffsetJson(*theirs.sensor_offset);
        j["baseline_name"] = other;
      }
      const std::string text = j.dump(2) + "\n";
      WriteFileAtomically(args->json, [&](std::ostream& out) { out << text; });
    }
  });
}

}  // namespace

void RegisterLocalizeCommands(CLI::App& app, int* exit_code) {
  RegisterLocate(app, exit_code);
  RegisterEval(app, exit_code);
}

}  // namespace sextant::cli
