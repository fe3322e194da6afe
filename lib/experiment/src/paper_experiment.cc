#include "sextant/experiment/paper_experiment.h"

#include <fmt/format.h>

#include <cmath>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "sextant/core/atomic_file.h"
#include "sextant/core/error.h"
#include "sextant/core/parallel.h"
#include "sextant/core/progress.h"
#include "sextant/evaluation/pose_error.h"
#include "sextant/evaluation/pose_list.h"
#include "sextant/image/gray_decoder.h"
#include "sextant/localize/absolute_pose.h"
#include "sextant/localize/matcher.h"
#include "sextant/map_builder/builder.h"
#include "sextant/plot/chart.h"
#include "sextant/sfm/colmap.h"
#include "sextant/sfm/normals.h"

namespace sextant {

void PaperExperimentOptions::Check() const {
  if (repeats < 1 || repeats > 1000) throw InputError("repeats must be in [1, 1000]");
  if (th_v_sweep.empty() && th_d_sweep.empty()) throw InputError("nothing to sweep");
}

namespace {

struct Setting {
  std::string sweep;  // "th_v" or "th_d"
  std::string label;  // the swept value
  MapBuilderOptions options;
};

struct Cell {  // one query under one setting
  std::size_t keypoints = 0;
  int registered = 0;                                    // of the repeats
  double rotation_mean = NAN, rotation_std = NAN;        // radians, as in the paper's Fig. 8
  double translation_mean = NAN, translation_std = NAN;  // eq. (3), relative
  Rigid3 last_pose;
};

std::pair<double, double> MeanStd(const std::vector<double>& v) {
  if (v.empty()) return {NAN, NAN};
  double mean = 0;
  for (double x : v) mean += x;
  mean /= static_cast<double>(v.size());
  double var = 0;
  for (double x : v) var += (x - mean) * (x - mean);
  return {mean, std::sqrt(var / static_cast<double>(v.size()))};
}

// Fig. 9: the map's keypoints projected with the estimated pose onto the query image.
void WriteOverlay(const std::filesystem::path& image_path, const KeypointMap& map,
                  const Camera& camera, const Rigid3& pose, const std::filesystem::path& out) {
  cv::Mat image = cv::imread(image_path.string(), cv::IMREAD_COLOR);
  if (image.empty()) ThrowInputError(image_path, "cannot read image");
  const int radius = std::max(1, image.cols / 400);
  for (const Eigen::Vector3d& X : map.positions) {
    const Eigen::Vector3d p = pose * X;
    if (p.z() <= 0) continue;
    const Eigen::Vector2d uv = camera.ImageFromCam(p);
    cv::circle(image,
               {static_cast<int>(std::lround(uv.x())), static_cast<int>(std::lround(uv.y()))},
               radius, cv::Scalar(40, 230, 40), cv::FILLED, cv::LINE_AA);
  }
  std::vector<unsigned char> png;
  cv::imencode(".png", image, png);
  WriteFileAtomically(out, [&](std::ostream& o) {
    o.write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
  });
}

}  // namespace

std::string RunPaperExperiment(const std::filesystem::path& dataset,
                               const std::filesystem::path& out,
                               const PaperExperimentOptions& options) {
  options.Check();
  const std::vector<PosedCamera> cameras = ReadPosedCameras(dataset / "cameras_w2c.txt");
  std::vector<const PosedCamera*> queries;
  std::vector<std::string> query_names;
  for (std::size_t i = 2; i < cameras.size(); i += 4) {
    queries.push_back(&cameras[i]);
    query_names.push_back(cameras[i].name);
  }
  if (queries.empty()) ThrowInputError(dataset / "cameras_w2c.txt", "too few images for a split");

  // The training model: the split's own when the data set has it (its points never saw a
  // query), else the full model with the queries excluded.
  Reconstruction rec;
  std::vector<std::string> exclude;
  if (std::filesystem::is_directory(dataset / "colmap" / "train_split")) {
    rec = ReadColmap(dataset / "colmap" / "train_split");
  } else {
    rec = ReadColmap(dataset / "colmap");
    exclude = query_names;
  }
  EstimateNormals({}, &rec);

  // SIFT once per image: the maps differ only in how they use the features.
  std::map<std::string, Features> features;
  std::mutex mutex;
  ParallelFor(cameras.size(),
              [&](std::size_t i) {
                Features f;
                CreateFeatureExtractor({})->Extract(
                    ReadGrayImage(dataset / "images" / cameras[i].name), &f);
                std::lock_guard lock(mutex);
                features[cameras[i].name] = std::move(f);
              },
              {.num_threads = 0, .label = "SIFT", .show_progress = options.show_progress});
  const FeatureSource source = [&](const Image& image, const Camera&, Features* f) {
    *f = features.at(image.name);
  };

  std::vector<Setting> settings;
  auto paper_like = [&] {
    // The paper's rule, with SIFT's orientation duplicates merged (docs/map-builder.md): counted
    // literally, th_v >= 4 keeps almost nothing on small training sets.
    MapBuilderOptions o = MapBuilderOptions::Paper();
    o.duplicates = DuplicateRule::kMergeSamePosition;
    o.exclude_images = exclude;
    o.show_progress = false;
    return o;
  };
  for (int th_v : options.th_v_sweep) {
    Setting s{"th_v", std::to_string(th_v), paper_like()};
    s.options.th_v = th_v;
    settings.push_back(s);
  }
  for (double th_d : options.th_d_sweep) {
    Setting s{"th_d", fmt::format("{:g}", th_d), paper_like()};
    s.options.th_v = 0;
    s.options.th_d = th_d;
    settings.push_back(s);
  }
  Setting defaults{"defaults", "defaults", MapBuilderOptions{}};
  defaults.options.exclude_images = exclude;
  defaults.options.show_progress = false;
  settings.push_back(defaults);

  const ExtractorInfo info = CreateFeatureExtractor({})->Info();
  std::vector<std::vector<Cell>> cells(settings.size(), std::vector<Cell>(queries.size()));
  std::vector<std::shared_ptr<const KeypointMap>> maps(settings.size());
  ProgressBar progress("estimating", settings.size() * queries.size(), options.show_progress);
  for (std::size_t s = 0; s < settings.size(); ++s) {
    maps[s] = std::make_shared<const KeypointMap>(
        BuildKeypointMap(rec, source, info, settings[s].options).map);
    ParallelFor(queries.size(),
                [&](std::size_t q) {
                  Cell& cell = cells[s][q];
                  cell.keypoints = maps[s]->size();
                  std::vector<double> rotation, translation;
                  if (maps[s]->size() < 4) {
                    progress.Advance();
                    return;
                  }
                  // Matching is deterministic: match once, then repeat RANSAC with new draws.
                  const Features& f = features.at(queries[q]->name);
                  const Camera& camera = queries[q]->camera;
                  const DescriptorMatcher matcher(*maps[s], {});
                  std::vector<Match2D3D> matches;
                  matcher.Match(f, &matches);
                  std::vector<BearingObservation> observations;
                  std::vector<Eigen::Vector3d> points;
                  const CameraDomain domain = camera.Domain();
                  for (const Match2D3D& m : matches) {
                    BearingObservation o;
                    if (!ObservePixel(camera, domain,
                                      {f.keypoints[m.query].x, f.keypoints[m.query].y}, &o)) {
                      continue;
                    }
                    observations.push_back(o);
                    points.push_back(maps[s]->positions[m.keypoint]);
                  }
                  AbsolutePoseEstimator estimator({}, observations.size());
                  for (int r = 0; r < options.repeats; ++r) {
                    estimator.Reseed(0x5eca7 + static_cast<std::uint64_t>(r) * 7919);
                    PoseEstimate estimate;
                    if (!estimator.Estimate(observations, points, &estimate)) continue;
                    const PoseError e =
                        ComparePoses(estimate.cam_from_world, queries[q]->cam_from_world);
                    rotation.push_back(e.rotation_deg * M_PI / 180);
                    translation.push_back(e.translation_relative);
                    cell.last_pose = estimate.cam_from_world;
                    ++cell.registered;
                  }
                  std::tie(cell.rotation_mean, cell.rotation_std) = MeanStd(rotation);
                  std::tie(cell.translation_mean, cell.translation_std) = MeanStd(translation);
                  progress.Advance();
                },
                {.num_threads = 0, .label = "", .show_progress = false});
  }
  progress.Finish();

  std::error_code error;
  std::filesystem::create_directories(out, error);
  if (error) throw IoError(fmt::format("cannot create {}: {}", out.string(), error.message()));

  // Table and JSON.
  std::string md = fmt::format(
      "{}: {} training images, {} queries, {} estimates per query and setting. Rotation error "
      "(eq. 4) in radians and translation error (eq. 3) relative, mean +- standard deviation.\n\n"
      "| sweep | value | keypoints |",
      dataset.filename().string(), rec.images.size() - exclude.size(), queries.size(),
      options.repeats);
  for (const std::string& q : query_names) md += fmt::format(" {} rotation | {} eq. 3 |", q, q);
  md += "\n|---|---|---|" + [&] {
    std::string sep;
    for (std::size_t i = 0; i < 2 * query_names.size(); ++i) sep += "---|";
    return sep;
  }() + "\n";
  nlohmann::json results = nlohmann::json::array();
  for (std::size_t s = 0; s < settings.size(); ++s) {
    md += fmt::format("| {} | {} | {} |", settings[s].sweep, settings[s].label, maps[s]->size());
    nlohmann::json per_query = nlohmann::json::array();
    for (std::size_t q = 0; q < queries.size(); ++q) {
      const Cell& c = cells[s][q];
      if (c.registered == 0) {
        md += " not registered | not registered |";
      } else {
        md += fmt::format(" {:.5f} +- {:.5f} | {:.5f} +- {:.5f} |", c.rotation_mean, c.rotation_std,
                          c.translation_mean, c.translation_std);
      }
      per_query.push_back({{"query", query_names[q]},
                           {"registered", c.registered},
                           {"rotation_rad_mean", c.rotation_mean},
                           {"rotation_rad_std", c.rotation_std},
                           {"translation_rel_mean", c.translation_mean},
                           {"translation_rel_std", c.translation_std}});
    }
    md += "\n";
    results.push_back({{"sweep", settings[s].sweep},
                       {"value", settings[s].label},
                       {"keypoints", maps[s]->size()},
                       {"queries", per_query}});
  }
  const nlohmann::json all = {{"dataset", dataset.string()},
                              {"repeats", options.repeats},
                              {"training_images", rec.images.size() - exclude.size()},
                              {"results", results}};
  const std::string json_text = all.dump(2) + "\n";
  WriteFileAtomically(out / "results.json", [&](std::ostream& o) { o << json_text; });
  WriteFileAtomically(out / "table.md", [&](std::ostream& o) { o << md; });

  // Fig. 8: four panels, a line per query with the standard deviation as error bars.
  auto panel = [&](const std::string& sweep, bool rotation, const std::string& name) {
    // Settings where some query was never registered have no error to plot: they are left
    // out of the figure (the table says "not registered").
    std::vector<std::size_t> plotted;
    for (std::size_t s = 0; s < settings.size(); ++s) {
      if (settings[s].sweep != sweep) continue;
      bool every_query = true;
      for (std::size_t q = 0; q < queries.size(); ++q) {
        every_query = every_query && cells[s][q].registered > 0;
      }
      if (every_query) plotted.push_back(s);
    }
    if (plotted.empty()) return;
    plot::Chart chart;
    chart.title = fmt::format("Fig. 8: {} error for {}{}", rotation ? "rotation" : "translation",
                              sweep, sweep == "th_v" ? " (th_d = 5)" : " (th_v = 0)");
    chart.x_label = sweep;
    chart.y_label = rotation ? "rotation error (rad), eq. 4" : "relative translation error, eq. 3";
    for (std::size_t s : plotted) chart.categories.push_back(settings[s].label);
    for (std::size_t q = 0; q < queries.size(); ++q) {
      std::vector<double> values, errors;
      for (std::size_t s : plotted) {
        const Cell& c = cells[s][q];
        values.push_back(rotation ? c.rotation_mean : c.translation_mean);
        errors.push_back(rotation ? c.rotation_std : c.translation_std);
      }
      chart.series.push_back(plot::LineSeries(query_names[q], values, errors));
    }
    plot::WriteChart(chart, out / name, plot::ChartFormats::kPngAndSvg);
  };
  panel("th_v", true, "fig8a_rotation_th_v");
  panel("th_d", true, "fig8b_rotation_th_d");
  panel("th_v", false, "fig8c_translation_th_v");
  panel("th_d", false, "fig8d_translation_th_d");

  // Fig. 9: overlays with the defaults' map and pose.
  const std::size_t d = settings.size() - 1;
  for (std::size_t q = 0; q < queries.size(); ++q) {
    if (cells[d][q].registered == 0) continue;
    WriteOverlay(
        dataset / "images" / queries[q]->name, *maps[d], queries[q]->camera, cells[d][q].last_pose,
        out / fmt::format("fig9_{}.png", std::filesystem::path(query_names[q]).stem().string()));
  }
  return md;
}

}  // namespace sextant
