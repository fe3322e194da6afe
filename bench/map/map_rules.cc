// Which map-building rule serves held-out localization best? For each shared scene: build maps
// from the training split under several rules, localize the held-out queries with OpenCV's
// baseline (SIFT, exact 2-NN + Lowe's ratio, solvePnPRansac AP3P, solvePnPRefineLM), and print
// keypoints, registration and median errors per rule (a Markdown table, and JSON).
//
//   bench_map_rules [--data DIR] [--scene NAME]... [--rules all|candidates] [--json OUT]
//
// The split: in cameras_w2c.txt order, every fourth image starting with the third is a query.
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

#include "bench_data.h"
#include "sextant/core/atomic_file.h"
#include "sextant/core/parallel.h"
#include "sextant/core/statistics.h"
#include "sextant/evaluation/pose_list.h"
#include "sextant/features/extractor.h"
#include "sextant/image/gray_decoder.h"
#include "sextant/map_builder/builder.h"
#include "sextant/sfm/colmap.h"
#include "sextant/sfm/normals.h"

namespace sextant {
namespace {

struct Rule {
  std::string name;
  MapBuilderOptions options;
  NormalSource normals = NormalSource::kPca;
  bool rootsift = false;
};

struct QueryResult {
  bool registered = false;
  int matches = 0, inliers = 0;
  double rotation_deg = NAN, translation_rel = NAN;
};

// OpenCV's baseline localizer against the map's descriptors.
QueryResult Localize(const KeypointMap& map, const Features& query, const PosedCamera& truth) {
  QueryResult r;
  if (map.size() < 4) return r;
  cv::Mat train(static_cast<int>(map.num_descriptors()), kDescriptorSize, CV_8U,
                const_cast<std::uint8_t*>(map.descriptors.data()));
  cv::Mat query_desc(static_cast<int>(query.size()), kDescriptorSize, CV_8U,
                     const_cast<std::uint8_t*>(query.descriptors.data()));
  cv::Mat train_f, query_f;
  train.convertTo(train_f, CV_32F);
  query_desc.convertTo(query_f, CV_32F);
  // Descriptor row -> keypoint.
  std::vector<int> keypoint_of(map.num_descriptors());
  for (std::size_t i = 0; i < map.size(); ++i) {
    for (std::uint32_t d = map.descriptor_offsets[i]; d < map.descriptor_offsets[i + 1]; ++d) {
      keypoint_of[d] = static_cast<int>(i);
    }
  }
  cv::BFMatcher matcher(cv::NORM_L2);
  std::vector<std::vector<cv::DMatch>> knn;
  matcher.knnMatch(query_f, train_f, knn, 2);
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  for (const auto& m : knn) {
    if (m.size() < 2) continue;
    const bool same_point = keypoint_of[static_cast<std::size_t>(m[0].trainIdx)] ==
                            keypoint_of[static_cast<std::size_t>(m[1].trainIdx)];
    if (!same_point && m[0].distance > 0.8f * m[1].distance) continue;
    const Eigen::Vector3d& X = map.positions[static_cast<std::size_t>(
        keypoint_of[static_cast<std::size_t>(m[0].trainIdx)])];
    const Keypoint& k = query.keypoints[static_cast<std::size_t>(m[0].queryIdx)];
    object.emplace_back(X.x(), X.y(), X.z());
    image.emplace_back(k.x, k.y);
  }
  r.matches = static_cast<int>(object.size());
  if (object.size() < 6) return r;
  const Camera& c = truth.camera;
  const cv::Matx33d K(c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
  cv::Mat rvec, tvec;
  std::vector<int> inliers;
  const float threshold = static_cast<float>(3.0 * std::max(1.0, c.width / 1000.0));
  if (!cv::solvePnPRansac(object, image, K, cv::noArray(), rvec, tvec, false, 10000, threshold,
                          0.9999, inliers, cv::SOLVEPNP_AP3P) ||
      inliers.size() < 12) {
    r.inliers = static_cast<int>(inliers.size());
    return r;
  }
  std::vector<cv::Point3d> in_obj;
  std::vector<cv::Point2d> in_img;
  for (int i : inliers) {
    in_obj.push_back(object[static_cast<std::size_t>(i)]);
    in_img.push_back(image[static_cast<std::size_t>(i)]);
  }
  cv::solvePnPRefineLM(in_obj, in_img, K, cv::noArray(), rvec, tvec);
  cv::Matx33d R;
  cv::Rodrigues(rvec, R);
  Eigen::Matrix3d R_est;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) R_est(i, j) = R(i, j);
  const Eigen::Vector3d t_est(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  const Eigen::Matrix3d R_true = truth.cam_from_world.rotation.toRotationMatrix();
  const Eigen::Vector3d& t_true = truth.cam_from_world.translation;
  // Eq. (4) and eq. (3) of the paper.
  const double cos_angle = std::clamp(((R_true * R_est.transpose()).trace() - 1) / 2, -1.0, 1.0);
  r.registered = true;
  r.inliers = static_cast<int>(inliers.size());
  r.rotation_deg = std::acos(cos_angle) * 180 / M_PI;
  r.translation_rel = (t_true - t_est).norm() / t_est.norm();
  return r;
}

// The candidates for the builder's defaults: th_d at several radii under two th_v rules.
std::vector<Rule> DefaultCandidates() {
  std::vector<Rule> rules;
  for (double th_d : {1.0, 1.5, 2.0, 3.0}) {
    for (bool relative : {false, true}) {
      MapBuilderOptions o;
      o.show_progress = false;
      o.th_d = th_d;
      o.th_v = relative ? 1 : 2;
      o.min_detection_ratio = relative ? 0.3 : 0.0;
      rules.push_back(
          {fmt::format("merged, th_d {}, th_v {}, ratio {}", th_d, o.th_v, o.min_detection_ratio),
           o});
    }
  }
  Rule defaults{"defaults", {}};
  defaults.options.show_progress = false;
  rules.push_back(defaults);
  return rules;
}

std::vector<Rule> Rules() {
  std::vector<Rule> rules;
  auto base = [] {
    MapBuilderOptions o;
    o.show_progress = false;
    return o;
  };
  Rule paper{"paper (literal, th_d 5, th_v 7)", MapBuilderOptions::Paper()};
  paper.options.show_progress = false;
  rules.push_back(paper);
  Rule merged = paper;
  merged.name = "paper thresholds, duplicates merged";
  merged.options.duplicates = DuplicateRule::kMergeSamePosition;
  rules.push_back(merged);
  for (double th_d : {5.0, 3.0, 1.0}) {
    for (int th_v : {0, 1, 2, 3, 4}) {
      Rule r{fmt::format("merged, th_d {}, th_v {}", th_d, th_v), base()};
      r.options.th_d = th_d;
      r.options.th_v = th_v;
      r.options.min_detection_ratio = 0;
      rules.push_back(r);
    }
  }
  for (double ratio : {0.2, 0.3, 0.5}) {
    Rule r{fmt::format("merged, th_d 3, th_v 1, ratio {}", ratio), base()};
    r.options.th_d = 3;
    r.options.th_v = 1;
    r.options.min_detection_ratio = ratio;
    rules.push_back(r);
  }
  // Variations of the defaults, one option at a time.
  rules.push_back({"defaults (th_d 1.5, th_v 1, ratio 0.3)", base()});
  for (auto a : {DescriptorAggregation::kRenormalizedMean, DescriptorAggregation::kMedoid,
                 DescriptorAggregation::kAll}) {
    Rule r{fmt::format("defaults, {} descriptor", DescriptorAggregationName(a)), base()};
    r.options.aggregation = a;
    rules.push_back(r);
  }
  Rule occlusion{"defaults, occlusion test", base()};
  occlusion.options.occlusion_test = true;
  rules.push_back(occlusion);
  rules.push_back({"defaults, view-direction normals", base(), NormalSource::kViewDirection});
  rules.push_back({"defaults, no normals (no culling)", base(), NormalSource::kNone});
  Rule literal{"defaults, duplicates counted literally", base()};
  literal.options.duplicates = DuplicateRule::kLiteral;
  rules.push_back(literal);
  rules.push_back({"defaults, RootSIFT", base(), NormalSource::kPca, true});
  return rules;
}

nlohmann::json RunScene(const std::filesystem::path& scene, const std::vector<Rule>& rules) {
  const std::vector<PosedCamera> cameras = ReadPosedCameras(scene / "cameras_w2c.txt");
  std::vector<const PosedCamera*> queries;
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    if (i % 4 == 2) queries.push_back(&cameras[i]);
  }
  Reconstruction rec = ReadColmap(scene / "colmap" / "train_split" / "sparse_bin");

  // Features of every image, once per descriptor kind: the builds below only differ in how
  // they use them.
  std::map<bool, std::map<std::string, Features>> features;  // by "is RootSIFT"
  std::mutex mutex;
  double sift_seconds = 0;
  cv::setNumThreads(1);
  auto extract_all = [&](bool rootsift) {
    ExtractorOptions options;
    if (rootsift) options.normalization = DescriptorNormalization::kRootSift;
    ParallelFor(
        cameras.size(),
        [&](std::size_t i) {
          Features f;
          const auto t0 = std::chrono::steady_clock::now();
          CreateFeatureExtractor(options)->Extract(
              ReadGrayImage(scene / "images" / cameras[i].name), &f);
          const double s =
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          std::lock_guard lock(mutex);
          if (!rootsift) sift_seconds += s;
          features[rootsift][cameras[i].name] = std::move(f);
        },
        {.num_threads = 0, .label = "SIFT " + scene.filename().string(), .show_progress = true});
  };
  extract_all(false);

  std::map<NormalSource, Reconstruction> with_normals;
  nlohmann::json rows = nlohmann::json::array();
  fmt::print("\n### {} ({} training images, {} queries, {} points, SIFT {:.2f} s per image)\n\n",
             scene.filename().string(), rec.images.size(), queries.size(), rec.points.size(),
             sift_seconds / static_cast<double>(cameras.size()));
  fmt::print(
      "| rule | keypoints | registered | median rot (deg) | median eq. 3 (%) | median inliers |\n");
  fmt::print("|---|---|---|---|---|---|\n");
  for (const Rule& rule : rules) {
    if (!with_normals.count(rule.normals)) {
      Reconstruction copy = rec;
      if (rule.normals != NormalSource::kNone) {
        NormalEstimationOptions n;
        n.method = rule.normals;
        EstimateNormals(n, &copy);
      }
      with_normals.emplace(rule.normals, std::move(copy));
    }
    if (!features.count(rule.rootsift)) extract_all(rule.rootsift);
    const std::map<std::string, Features>& cache = features.at(rule.rootsift);
    const FeatureSource source = [&](const Image& image, const Camera&, Features* out) {
      *out = cache.at(image.name);
    };
    ExtractorOptions extractor_options;
    if (rule.rootsift) extractor_options.normalization = DescriptorNormalization::kRootSift;
    const auto t0 = std::chrono::steady_clock::now();
    const MapBuildResult built =
        BuildKeypointMap(with_normals.at(rule.normals), source,
                         CreateFeatureExtractor(extractor_options)->Info(), rule.options);
    const double build_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::vector<double> rot, trans, inl;
    int registered = 0;
    for (const PosedCamera* q : queries) {
      const QueryResult r = Localize(built.map, cache.at(q->name), *q);
      if (!r.registered) continue;
      ++registered;
      rot.push_back(r.rotation_deg);
      trans.push_back(100 * r.translation_rel);
      inl.push_back(r.inliers);
    }
    fmt::print("| {} | {} | {}/{} | {:.4f} | {:.4f} | {:.0f} |\n", rule.name, built.map.size(),
               registered, queries.size(), Median(rot), Median(trans), Median(inl));
    std::cout.flush();
    rows.push_back({{"rule", rule.name},
                    {"keypoints", built.map.size()},
                    {"points_in", built.map.points_in},
                    {"registered", registered},
                    {"queries", queries.size()},
                    {"median_rotation_deg", Median(rot)},
                    {"median_translation_percent", Median(trans)},
                    {"median_inliers", Median(inl)},
                    {"rotation_deg", rot},
                    {"translation_percent", trans},
                    {"build_seconds_matching_only", build_s}});
  }
  return {{"scene", scene.filename().string()},
          {"sift_seconds_per_image", sift_seconds / static_cast<double>(cameras.size())},
          {"rows", rows}};
}

}  // namespace
}  // namespace sextant

int main(int argc, char** argv) {
  CLI::App app("The map builder's keep rules, measured by localizing the held-out images");
  std::filesystem::path data;
  std::vector<std::string> scenes;
  std::string json_out, rules = "all";
  sextant::bench::AddDataOption(app, &data);
  app.add_option("--scene", scenes, "a scene folder under --data (repeatable; default: all three)");
  app.add_option("--rules", rules, "all, or only the candidates for the default")
      ->check(CLI::IsMember({"all", "candidates"}));
  app.add_option("--json", json_out, "write the results as JSON");
  CLI11_PARSE(app, argc, argv);
  const bool candidates = rules == "candidates";
  if (scenes.empty()) {
    scenes = {"strecha_fountain_P11_quarter", "strecha_fountain_P11", "strecha_herzjesu_P25"};
  }
  return sextant::bench::RunOrReport([&] {
    nlohmann::json all = nlohmann::json::array();
    for (const std::string& s : scenes) {
      all.push_back(sextant::RunScene(
          data / s, candidates ? sextant::DefaultCandidates() : sextant::Rules()));
    }
    sextant::bench::WriteJsonReport(json_out, all);
  });
}
