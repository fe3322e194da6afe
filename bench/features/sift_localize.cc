// Held-out localization with maps built by each SIFT: the house split (every fourth image of
// cameras_w2c.txt from the third is a query; the map from colmap/train_split with PCA normals
// and the builder's defaults), then Sextant's Localizer on every query. Prints registration and
// median errors (eq. 4 rotation, eq. 3 translation) per scene and extractor, and JSON.
//
//   bench_sift_localize [--data DIR] [--scene NAME]... [--threads N] [--sweep] [--exact]
//                       [--json OUT]
//
// --exact makes the matcher exhaustive: the default's randomised KD-trees (FLANN) change the
// matches, and the medians, from run to run.
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>
#include <optional>

#include "bench_data.h"
#include "sextant/core/atomic_file.h"
#include "sextant/core/parallel.h"
#include "sextant/core/statistics.h"
#include "sextant/evaluation/pose_error.h"
#include "sextant/evaluation/pose_list.h"
#include "sextant/features/extractor.h"
#include "sextant/image/gray_decoder.h"
#include "sextant/localize/localizer.h"
#include "sextant/map_builder/builder.h"
#include "sextant/sfm/colmap.h"
#include "sextant/sfm/normals.h"

namespace sextant {
namespace {

struct Config {
  std::string name;
  ExtractorOptions options;  // of the queries (the tracker)
  // Of the training images when they differ. Today's Localizer refuses such a map (its extractor
  // identity differs): the map is given the queries' identity to measure the pair.
  std::optional<ExtractorOptions> map_options;
};

// With `sweep`, variants of the first octave 0 that find more keypoints, to see whether they
// close the gap to the doubled octave.
std::vector<Config> Configs(bool sweep) {
  ExtractorOptions zero, doubled;
  zero.implementation = doubled.implementation = "sextant-sift";
  doubled.sextant_sift.first_octave = -1;
  std::vector<Config> configs = {{"opencv-sift", {}, {}},
                                 {"sextant-sift (first octave 0)", zero, {}},
                                 {"sextant-sift (first octave -1)", doubled, {}},
                                 {"map first octave -1, queries first octave 0", zero, doubled}};
  if (sweep) {
    for (const double contrast : {0.03, 0.02}) {
      ExtractorOptions o = zero;
      o.contrast_threshold = contrast;
      configs.push_back(
          {fmt::format("sextant-sift (first octave 0, contrast {})", contrast), o, {}});
    }
    for (const int layers : {4, 5}) {
      ExtractorOptions o = zero;
      o.num_octave_layers = layers;
      configs.push_back({fmt::format("sextant-sift (first octave 0, {} layers)", layers), o, {}});
    }
    for (const double sigma : {1.2, 1.0}) {
      ExtractorOptions o = zero;
      o.sigma = sigma;
      configs.push_back({fmt::format("sextant-sift (first octave 0, sigma {})", sigma), o, {}});
    }
  }
  return configs;
}

nlohmann::json RunScene(const std::filesystem::path& scene, int threads, bool sweep, bool exact) {
  const std::vector<PosedCamera> cameras = ReadPosedCameras(scene / "cameras_w2c.txt");
  std::vector<const PosedCamera*> queries;
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    if (i % 4 == 2) queries.push_back(&cameras[i]);
  }
  Reconstruction rec = ReadColmap(scene / "colmap" / "train_split" / "sparse_bin");
  EstimateNormals({}, &rec);
  fmt::print("\n### {} ({} training images, {} queries, {} points)\n\n", scene.filename().string(),
             rec.images.size(), queries.size(), rec.points.size());
  fmt::print(
      "| extractor | SIFT s/image (with buffer allocation) | keypoints/image | map keypoints | "
      "registered | median rot "
      "(deg) | median eq. 3 (%) | median inliers |\n|---|---|---|---|---|---|---|---|\n");
  nlohmann::json rows = nlohmann::json::array();
  // Features of every image, once per extractor.
  struct Extracted {
    std::map<std::string, Features> features;
    double seconds_per_image = 0, keypoints_per_image = 0;
  };
  std::map<std::string, Extracted> cache;
  auto extract = [&](const ExtractorOptions& options) -> const Extracted& {
    const std::string key = CreateFeatureExtractor(options)->Info().ToString();
    if (auto it = cache.find(key); it != cache.end()) return it->second;
    Extracted& e = cache[key];
    std::mutex mutex;
    ParallelFor(cameras.size(),
                [&](std::size_t i) {
                  Features f;
                  const cv::Mat image = ReadGrayImage(scene / "images" / cameras[i].name);
                  const auto t0 = std::chrono::steady_clock::now();
                  CreateFeatureExtractor(options)->Extract(image, &f);
                  const double s =
                      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
                  std::lock_guard lock(mutex);
                  e.seconds_per_image += s / static_cast<double>(cameras.size());
                  e.keypoints_per_image +=
                      static_cast<double>(f.size()) / static_cast<double>(cameras.size());
                  e.features[cameras[i].name] = std::move(f);
                },
                {.num_threads = threads, .label = "", .show_progress = false});
    return e;
  };
  for (const Config& config : Configs(sweep)) {
    const Extracted& query_features = extract(config.options);
    const Extracted& map_features = extract(config.map_options.value_or(config.options));
    const std::map<std::string, Features>& features = query_features.features;
    const double seconds = query_features.seconds_per_image;
    const double keypoints = query_features.keypoints_per_image;
    const FeatureSource source = [&](const Image& image, const Camera&, Features* out) {
      *out = map_features.features.at(image.name);
    };
    MapBuilderOptions builder;
    builder.show_progress = false;
    auto map = std::make_shared<const KeypointMap>(
        BuildKeypointMap(rec, source, CreateFeatureExtractor(config.options)->Info(), builder).map);
    LocalizerOptions localizer_options;
    localizer_options.extractor = config.options;
    // FLANN's randomised trees (the default above 4e6 descriptor pairs) vary from run to run.
    if (exact) localizer_options.matcher.index = MatcherIndex::kExact;
    Localizer localizer(map, localizer_options);
    std::vector<double> rot, trans, inliers;
    nlohmann::json per_query = nlohmann::json::array();
    for (const PosedCamera* q : queries) {
      const LocalizationResult r = localizer.LocalizeFeatures(features.at(q->name), q->camera);
      const bool registered = r.pose.verdict != PoseVerdict::kLost;
      nlohmann::json entry = {{"query", q->name},
                              {"verdict", PoseVerdictName(r.pose.verdict)},
                              {"matches", r.matches},
                              {"inliers", r.pose.num_inliers}};
      if (registered) {
        const PoseError e = ComparePoses(r.pose.cam_from_world, q->cam_from_world);
        rot.push_back(e.rotation_deg);
        trans.push_back(100 * e.translation_relative);
        inliers.push_back(r.pose.num_inliers);
        entry["rotation_deg"] = e.rotation_deg;
        entry["translation_percent"] = 100 * e.translation_relative;
      }
      per_query.push_back(entry);
    }
    fmt::print("| {} | {:.3f} | {:.0f} | {} | {}/{} | {:.4f} | {:.4f} | {:.0f} |\n", config.name,
               seconds, keypoints, map->size(), rot.size(), queries.size(), Median(rot),
               Median(trans), Median(inliers));
    std::cout.flush();
    rows.push_back(
        {{"extractor", config.name},
         {"settings", CreateFeatureExtractor(config.options)->Info().ToString()},
         {"map_settings",
          CreateFeatureExtractor(config.map_options.value_or(config.options))->Info().ToString()},
         {"sift_seconds_per_image", seconds},
         {"keypoints_per_image", keypoints},
         {"map_keypoints", map->size()},
         {"registered", rot.size()},
         {"queries", queries.size()},
         {"median_rotation_deg", Median(rot)},
         {"median_translation_percent", Median(trans)},
         {"per_query", per_query}});
  }
  return {{"scene", scene.filename().string()}, {"rows", rows}};
}

}  // namespace
}  // namespace sextant

int main(int argc, char** argv) {
  CLI::App app("Localization of the held-out images with each extractor's map");
  std::filesystem::path data;
  std::vector<std::string> scenes;
  std::string json_out;
  int threads = 1;
  bool sweep = false, exact = false;
  sextant::bench::AddDataOption(app, &data);
  app.add_option("--scene", scenes, "a scene folder under --data (repeatable; default: all three)");
  app.add_option("--threads", threads, "extraction threads (default 1)")
      ->check(CLI::Range(1, 1000000));
  app.add_flag("--sweep", sweep, "also variants of the first octave 0 that find more keypoints");
  app.add_flag("--exact", exact, "exact nearest neighbours instead of the KD-tree forest");
  app.add_option("--json", json_out, "write the results as JSON");
  CLI11_PARSE(app, argc, argv);
  if (scenes.empty()) {
    scenes = {"strecha_fountain_P11_quarter", "strecha_fountain_P11", "strecha_herzjesu_P25"};
  }
  return sextant::bench::RunOrReport([&] {
    cv::setNumThreads(1);  // one core per extraction (ParallelFor gives --threads of them)
    nlohmann::json all = nlohmann::json::array();
    for (const std::string& s : scenes) {
      all.push_back(sextant::RunScene(data / s, threads, sweep, exact));
    }
    sextant::bench::WriteJsonReport(json_out, all);
  });
}
