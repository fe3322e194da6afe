#include "sextant/map_builder/report.h"

#include <fmt/format.h>

#include <algorithm>
#include <nlohmann/json.hpp>

#include "sextant/core/atomic_file.h"
#include "sextant/core/error.h"
#include "sextant/plot/chart.h"

namespace sextant {

std::size_t KeypointsKept(const BuildStatistics& s, const MapBuilderOptions& options,
                          std::size_t radius_index, int th_v) {
  const std::vector<std::uint16_t>& n_i2 = s.num_detected_by_radius.at(radius_index);
  std::size_t kept = 0;
  for (std::size_t i = 0; i < n_i2.size(); ++i) {
    kept +=
        n_i2[i] > th_v && n_i2[i] > 0 && n_i2[i] >= options.min_detection_ratio * s.num_visible[i];
  }
  return kept;
}

namespace {

// Counts of each value 0..max of `values`.
std::vector<double> Histogram(const std::vector<std::uint16_t>& values, std::size_t max_value) {
  std::vector<double> counts(max_value + 1, 0);
  for (std::uint16_t v : values) counts[std::min<std::size_t>(v, max_value)] += 1;
  return counts;
}

std::vector<std::string> Range(std::size_t from, std::size_t to) {
  std::vector<std::string> labels;
  for (std::size_t v = from; v <= to; ++v) labels.push_back(std::to_string(v));
  return labels;
}

std::string RadiusLabel(double r) { return fmt::format("{:g}", r); }

}  // namespace

void WriteBuildReport(const BuildStatistics& s, const MapBuilderOptions& options,
                      const std::filesystem::path& dir) {
  if (s.num_detected_by_radius.size() != s.report_radii.size() || s.report_radii.empty()) {
    throw InputError("the build did not collect report statistics");
  }
  std::error_code error;
  std::filesystem::create_directories(dir, error);
  if (error) throw IoError(fmt::format("cannot create {}: {}", dir.string(), error.message()));
  const auto formats = plot::ChartFormats::kPngAndSvg;

  // Fig. 3: n_i1.
  const std::size_t max_visible = std::max<std::size_t>(
      1, s.num_visible.empty() ? 1 : *std::max_element(s.num_visible.begin(), s.num_visible.end()));
  plot::Chart fig3;
  fig3.title = fmt::format("Fig. 3: images each of {} points projects into", s.points_in);
  fig3.x_label = "n_i1 (training images the point projects into, visible)";
  fig3.y_label = "points";
  fig3.categories = Range(0, max_visible);
  fig3.series.push_back(plot::BarSeries("points", Histogram(s.num_visible, max_visible)));
  plot::WriteChart(fig3, dir / "fig3_n_i1", formats);

  // Fig. 4: n_i2 for each th_d; n_i2 = 0 dwarfs the rest and is left to the JSON.
  std::size_t max_detected = 1;
  for (const auto& v : s.num_detected_by_radius) {
    if (!v.empty())
      max_detected = std::max<std::size_t>(max_detected, *std::max_element(v.begin(), v.end()));
  }
  plot::Chart fig4;
  fig4.title = "Fig. 4: images in which each point appears as a 2D keypoint";
  fig4.x_label = "n_i2 (n_i2 = 0 omitted, see the JSON)";
  fig4.y_label = "points";
  fig4.categories = Range(1, max_detected);
  nlohmann::json zero_counts = nlohmann::json::object();
  for (std::size_t r = 0; r < s.report_radii.size(); ++r) {
    std::vector<double> h = Histogram(s.num_detected_by_radius[r], max_detected);
    zero_counts[RadiusLabel(s.report_radii[r])] = h[0];
    h.erase(h.begin());
    fig4.series.push_back(plot::BarSeries("th_d = " + RadiusLabel(s.report_radii[r]), h));
  }
  plot::WriteChart(fig4, dir / "fig4_n_i2", formats);

  // Fig. 6: per training image, for each th_d.
  for (std::size_t r = 0; r < s.report_radii.size(); ++r) {
    plot::Chart fig6;
    fig6.title = fmt::format("Fig. 6: points projected into each training image, th_d = {}",
                             RadiusLabel(s.report_radii[r]));
    fig6.x_label = "training image";
    fig6.y_label = "points";
    fig6.categories = s.image_names;
    fig6.width = std::max(800, 40 * static_cast<int>(s.image_names.size()) + 200);
    std::vector<double> rest, low, high;
    for (std::size_t j = 0; j < s.image_names.size(); ++j) {
      low.push_back(s.detected_low_per_image[r][j]);
      high.push_back(s.detected_high_per_image[r][j]);
      rest.push_back(static_cast<double>(s.projected_per_image[j]) - low.back() - high.back());
    }
    fig6.series.push_back(plot::StackedBarSeries("2D keypoint, n_i2 > 6", high));
    fig6.series.push_back(plot::StackedBarSeries("2D keypoint, n_i2 = 1..6", low));
    fig6.series.push_back(plot::StackedBarSeries("projected, not a 2D keypoint", rest));
    plot::WriteChart(
        fig6, dir / fmt::format("fig6_per_image_th_d_{}", RadiusLabel(s.report_radii[r])), formats);
  }

  // Keypoints kept for th_v x th_d: the paper's Fig. 4 as a table.
  nlohmann::json table = nlohmann::json::array();
  for (std::size_t r = 0; r < s.report_radii.size(); ++r) {
    nlohmann::json row = {{"th_d", s.report_radii[r]}};
    for (int th_v = 0; th_v <= 7; ++th_v) {
      row["th_v_" + std::to_string(th_v)] = KeypointsKept(s, options, r, th_v);
    }
    table.push_back(row);
  }
  const nlohmann::json summary = {
      {"points_in", s.points_in},
      {"training_images", s.training_images},
      {"images", s.image_names},
      {"sift_keypoints_per_image", s.keypoints_per_image},
      {"projected_per_image", s.projected_per_image},
      {"n_i2_zero_by_th_d", zero_counts},
      {"keypoints_kept", table},
      {"rule",
       {{"min_detection_ratio", options.min_detection_ratio},
        {"duplicates",
         options.duplicates == DuplicateRule::kLiteral ? "literal" : "merge-same-position"}}},
      {"seconds_total", s.seconds_total},
      {"seconds_per_image", s.seconds_per_image},
      {"seconds_sift_per_image",
       s.cpu_seconds_extraction /
           static_cast<double>(std::max<std::size_t>(1, s.training_images))}};
  const std::string text = summary.dump(2) + "\n";
  WriteFileAtomically(dir / "summary.json", [&](std::ostream& out) { out << text; });

  // The same table in Markdown, for notes and issues.
  std::string md =
      fmt::format("{} points in, {} training images; keypoints kept (n_i2 > th_v{}):\n\n| th_d |",
                  s.points_in, s.training_images,
                  options.min_detection_ratio > 0
                      ? fmt::format(" and n_i2 >= {:g} n_i1", options.min_detection_ratio)
                      : "");
  for (int th_v = 0; th_v <= 7; ++th_v) md += fmt::format(" th_v {} |", th_v);
  md += "\n|---|---|---|---|---|---|---|---|---|\n";
  for (std::size_t r = 0; r < s.report_radii.size(); ++r) {
    md += fmt::format("| {} |", RadiusLabel(s.report_radii[r]));
    for (int th_v = 0; th_v <= 7; ++th_v)
      md += fmt::format(" {} |", KeypointsKept(s, options, r, th_v));
    md += "\n";
  }
  md += fmt::format(
      "\nBuild: {:.2f} s per image (wall, all cores); SIFT {:.2f} s per image (one core).\n",
      s.seconds_per_image,
      s.cpu_seconds_extraction / static_cast<double>(std::max<std::size_t>(1, s.training_images)));
  WriteFileAtomically(dir / "summary.md", [&](std::ostream& out) { out << md; });
}

}  // namespace sextant
