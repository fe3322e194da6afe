// `sextant map build|info|export`.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "command.h"
#include "sextant/core/error.h"
#include "sextant/map/map_file.h"
#include "sextant/map_builder/builder.h"
#include "sextant/map_builder/export.h"
#include "sextant/map_builder/map_build.h"
#include "sextant/map_builder/report.h"
#include "sextant/sfm/colmap.h"

namespace sextant::cli {
namespace {

// A comma-separated list of names, or the path of a file with one name per line.
std::vector<std::string> ParseNameList(const std::string& value) {
  std::vector<std::string> names;
  std::error_code error;
  if (std::filesystem::is_regular_file(value, error)) {
    std::ifstream in(value);
    std::string line;
    while (std::getline(in, line)) {
      line.erase(0, line.find_first_not_of(" \t\r"));
      line.erase(line.find_last_not_of(" \t\r") + 1);
      if (!line.empty() && line[0] != '#') names.push_back(line);
    }
    return names;
  }
  std::stringstream s(value);
  std::string name;
  while (std::getline(s, name, ',')) {
    if (!name.empty()) names.push_back(name);
  }
  return names;
}

struct BuildArguments {
  std::string sfm, images, out, ply, report, exclude, normals = "pca", duplicates, aggregate;
  bool paper = false, rootsift = false, no_culling = false, no_progress = false,
       refine_points = false;
  MapBuilderOptions builder;
  ExtractorOptions extractor = DefaultMapExtractorOptions();
  // The options whose presence matters: given ones win over --paper's values and the defaults.
  CLI::Option *th_v = nullptr, *th_d = nullptr, *ratio = nullptr, *duplicates_option = nullptr,
              *contrast = nullptr, *first_octave = nullptr;
};

void AddBuildOptions(CLI::App* build, BuildArguments* args) {
  MapBuilderOptions* options = &args->builder;
  ExtractorOptions* extractor = &args->extractor;
  build
      ->add_option("--sfm", args->sfm, "COLMAP model folder (text or binary) or Bundler bundle.out")
      ->required();
  build->add_option("--images", args->images, "folder of the training images")->required();
  build->add_option("--out", args->out, "map file to write")->required();
  build->add_option("--ply", args->ply, "dense cloud (PLY) that replaces the SfM points");
  args->th_v =
      build->add_option("--th-v", options->th_v, "keep a point when n_i2 > th_v (default 1)");
  args->th_d = build->add_option("--th-d", options->th_d,
                                 "pixels: a projection matches a unique keypoint this close "
                                 "(default: 3x the model's median reprojection error, 1.5 to 6)");
  args->ratio = build->add_option("--min-ratio", options->min_detection_ratio,
                                  "also require n_i2 >= ratio * n_i1 (default 0.3; 0 disables)");
  build->add_flag("--paper", args->paper,
                  "the paper's exact rule: literal count, th_d 5, th_v 7 (other flags win)");
  build->add_option("--exclude-images", args->exclude,
                    "images left out of training: comma-separated names or a file of names");
  build->add_option("--normals", args->normals, "normals for points without: pca, view, none")
      ->check(CLI::IsMember({"pca", "view", "none"}));
  build->add_option("--max-view-angle", options->max_view_angle_deg,
                    "eq. (1) threshold in degrees (default 60)");
  build->add_flag("--no-culling", args->no_culling, "skip eq. (1) back-face culling");
  args->duplicates_option = build
                                ->add_option("--duplicates", args->duplicates,
                                             "SIFT keypoints at one position: merge (default) or "
                                             "literal")
                                ->check(CLI::IsMember({"merge", "literal"}));
  build->add_flag("--occlusion", options->occlusion_test, "depth test against the cloud");
  build
      ->add_option("--aggregate", args->aggregate,
                   "descriptors of a keypoint: all (every view's, default), mean (eq. 2), "
                   "renormalized-mean, medoid")
      ->check(CLI::IsMember({"mean", "renormalized-mean", "medoid", "all"}));
  build->add_flag("--rootsift", args->rootsift, "RootSIFT descriptors");
  build->add_flag("--refine-points", args->refine_points,
                  "re-triangulate each kept point from the extractor's own keypoints of it");
  build
      ->add_option("--extractor", extractor->implementation,
                   "sextant-sift (default: ~8x faster than OpenCV's at 640x480, for real-time "
                   "tracking; docs/features.md) or opencv-sift")
      ->check(CLI::IsMember(std::vector<std::string>{kOpenCvSiftName, kSextantSiftName}));
  args->first_octave =
      build
          ->add_option("--first-octave", extractor->sextant_sift.first_octave,
                       "sextant-sift: -1 doubles the image (default for training images up to "
                       "2000 px; locate then doubles its queries, sextantd still tracks at 0), "
                       "0 starts at full resolution (default above 2000 px), 1 halves it")
          ->check(CLI::Range(-1, 1));
  args->contrast =
      build
          ->add_option("--contrast-threshold", extractor->contrast_threshold,
                       "SIFT's DoG contrast threshold (default 0.02 for sextant-sift, 0.04 for "
                       "opencv-sift)")
          ->check(CLI::Range(0.001, 0.5));
  build->add_option("--max-features", extractor->max_features,
                    "strongest SIFT keypoints kept per image (0 = all)");
  build->add_option("--threads", options->num_threads, "worker threads (0 = one per core)");
  build->add_option("--report", args->report, "folder for the report (Figs. 3, 4, 6 and JSON)");
  build->add_flag("--no-progress", args->no_progress, "no progress bar");
}

MapBuilderOptions BuilderOptionsFrom(const BuildArguments& args) {
  const MapBuilderOptions& given = args.builder;
  MapBuilderOptions o = given;
  if (args.paper) {
    o = MapBuilderOptions::Paper();
    // Flags given explicitly win over --paper's values.
    if (args.th_v->count()) o.th_v = given.th_v;
    if (args.ratio->count()) o.min_detection_ratio = given.min_detection_ratio;
    o.max_view_angle_deg = given.max_view_angle_deg;
    o.occlusion_test = given.occlusion_test;
    o.num_threads = given.num_threads;
  }
  // A radius given on the command line is used as is; otherwise it follows the model.
  if (args.th_d->count()) {
    o.th_d = given.th_d;
    o.th_d_from_model = false;
  }
  if (args.duplicates_option->count()) {
    o.duplicates =
        args.duplicates == "literal" ? DuplicateRule::kLiteral : DuplicateRule::kMergeSamePosition;
  }
  if (!args.aggregate.empty()) {
    for (auto a : {DescriptorAggregation::kMean, DescriptorAggregation::kRenormalizedMean,
                   DescriptorAggregation::kMedoid, DescriptorAggregation::kAll}) {
      if (DescriptorAggregationName(a) == args.aggregate) o.aggregation = a;
    }
  }
  o.back_face_culling = !args.no_culling;
  if (args.refine_points) o.refine_points = true;
  o.show_progress = !args.no_progress;
  o.collect_report = !args.report.empty();
  if (!args.exclude.empty()) o.exclude_images = ParseNameList(args.exclude);
  return o;
}

void RegisterBuild(CLI::App* map, int* exit_code) {
  auto args = std::make_shared<BuildArguments>();
  CLI::App* build = map->add_subcommand("build", "Build a 3D keypoint map from an SfM model");
  AddBuildOptions(build, args.get());
  OnRun(build, exit_code, [args] {
    ExtractorOptions e = args->extractor;
    if (!args->contrast->count())
      e.contrast_threshold = DefaultMapContrastThreshold(e.implementation);
    if (args->rootsift) e.normalization = DescriptorNormalization::kRootSift;
    BuildMapFile({args->sfm, args->images, args->out, args->ply, args->report, args->normals,
                  BuilderOptionsFrom(*args), e, args->first_octave->count() == 0});
  });
}

nlohmann::json InfoJson(const KeypointMap& map, const std::string& path, double load_ms) {
  double mean_detected = 0;
  for (auto v : map.num_detected) mean_detected += v;
  if (map.size() > 0) mean_detected /= static_cast<double>(map.size());
  nlohmann::json images = nlohmann::json::array();
  for (const TrainingImage& im : map.images) images.push_back(im.name);
  return {{"path", path},
          {"format_version", kMapFormatVersion},
          {"keypoints", map.size()},
          {"points_in", map.points_in},
          {"descriptors", map.num_descriptors()},
          {"observations", map.observations.size()},
          {"mean_n_i2", mean_detected},
          {"observation_rms_px", map.observation_rms_px},
          {"training_images", map.images.size()},
          {"images", images},
          {"extractor",
           {{"name", map.extractor.name},
            {"version", map.extractor.version},
            {"settings", map.extractor.settings}}},
          {"settings", nlohmann::json::parse(map.settings_json)},
          {"load_ms", load_ms}};
}

void RegisterInfo(CLI::App* map, int* exit_code) {
  auto path = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  CLI::App* info = map->add_subcommand("info", "Show a map's counts and settings");
  info->add_option("map", *path, "map file")->required();
  info->add_flag("--json", *json, "print JSON");
  OnRun(info, exit_code, [=] {
    const auto t0 = std::chrono::steady_clock::now();
    const KeypointMap m = ReadMap(*path);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    const nlohmann::json j = InfoJson(m, *path, ms);
    if (*json) {
      fmt::print("{}\n", j.dump(2));
      return;
    }
    fmt::print("map           {}\n", *path);
    fmt::print("keypoints     {} (of {} points in)\n", m.size(), m.points_in);
    fmt::print("descriptors   {}\n", m.num_descriptors());
    fmt::print("observations  {} (mean n_i2 {:.2f})\n", m.observations.size(),
               j["mean_n_i2"].get<double>());
    fmt::print("training      {} images\n", m.images.size());
    fmt::print("error level   {:.2f} px RMS (keypoints against their observations)\n",
               m.observation_rms_px);
    fmt::print("extractor     {}\n", m.extractor.ToString());
    fmt::print("settings      {}\n", j["settings"].dump());
    fmt::print("loaded in     {:.1f} ms\n", ms);
  });
}

void RegisterExport(CLI::App* map, int* exit_code) {
  auto path = std::make_shared<std::string>();
  auto ply = std::make_shared<std::string>();
  auto sfm = std::make_shared<std::string>();
  CLI::App* e = map->add_subcommand("export", "Export the keypoints as a coloured PLY (Fig. 5)");
  e->add_option("map", *path, "map file")->required();
  e->add_option("--ply", *ply, "PLY file to write")->required();
  e->add_option("--sfm", *sfm, "COLMAP model whose points are drawn in grey under the keypoints");
  OnRun(e, exit_code, [=] {
    const KeypointMap m = ReadMap(*path);
    std::optional<Reconstruction> rec;
    if (!sfm->empty()) rec = ReadColmap(*sfm);
    ExportMapPly(m, rec ? &*rec : nullptr, *ply);
    spdlog::info("{}: {} keypoints{}", *ply, m.size(),
                 rec ? fmt::format(" over {} points", rec->points.size()) : "");
  });
}

}  // namespace

void RegisterMapCommands(CLI::App& app, int* exit_code) {
  CLI::App* map = app.add_subcommand("map", "Build and inspect 3D keypoint maps");
  map->require_subcommand(1);
  RegisterReconstructCommand(map, exit_code);
  RegisterBuild(map, exit_code);
  RegisterInfo(map, exit_code);
  RegisterExport(map, exit_code);
}

}  // namespace sextant::cli
