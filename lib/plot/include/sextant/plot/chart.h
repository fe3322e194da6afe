// Small chart writer for reports: bar histograms (grouped or stacked) over categories and line
// plots with error bars over categories or numeric x, rendered with cairo to PNG and/or SVG, with
// the chart's numbers beside them as JSON so that a figure can always be re-plotted elsewhere.
//
//   sextant::plot::Chart chart;
//   chart.title = "Track lengths";
//   chart.x_label = "views per track";
//   chart.y_label = "tracks";
//   chart.categories = {"2", "3", "4", "5+"};
//   chart.series.push_back(sextant::plot::BarSeries("fountain", {812, 340, 121, 57}));
//   sextant::plot::WriteChart(chart, out_dir / "track_lengths",
//                            sextant::plot::ChartFormats::kPngAndSvg);
//   // -> track_lengths.png, track_lengths.svg, track_lengths.json
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace sextant::plot {

enum class SeriesKind {
  kBars,         // one bar per category; several bar series stand side by side (grouped)
  kStackedBars,  // all stacked series share one bar per category, stacked in series order
  kLine,         // polyline with markers at each point
};

struct Series {
  std::string name;            // shown in the legend; a chart whose series are all unnamed has none
  std::vector<double> values;  // y per category, or per entry of Chart::x (or of this x)
  std::vector<double> errors;  // empty, or one std dev per value, drawn as a +-error bar
  SeriesKind kind = SeriesKind::kBars;
  // Lines on numeric x only: this series' own x (a trajectory seen from above, series of other
  // lengths), instead of Chart::x. In a line a NaN value is a gap: the line breaks there.
  std::vector<double> x;
  bool markers = true;  // lines: a marker at every point
};

// Shorthands (designated initialisers that skip fields trip GCC's -Wmissing-field-initializers).
inline Series BarSeries(std::string name, std::vector<double> values,
                        std::vector<double> errors = {}) {
  return {std::move(name), std::move(values), std::move(errors), SeriesKind::kBars, {}, true};
}
inline Series StackedBarSeries(std::string name, std::vector<double> values,
                               std::vector<double> errors = {}) {
  return {
      std::move(name), std::move(values), std::move(errors), SeriesKind::kStackedBars, {}, true};
}
inline Series LineSeries(std::string name, std::vector<double> values,
                         std::vector<double> errors = {}) {
  return {std::move(name), std::move(values), std::move(errors), SeriesKind::kLine, {}, true};
}
// A line through the points (x[i], y[i]), without markers (trajectories, long time series).
inline Series XYLineSeries(std::string name, std::vector<double> x, std::vector<double> y) {
  return {std::move(name), std::move(y), {}, SeriesKind::kLine, std::move(x), false};
}

// What to draw. Exactly one of `categories` (categorical x) and `x` (numeric x) is non-empty,
// unless every series has its own x; bar kinds need categorical x, lines take either (on
// categories they sit at the centres).
// When category labels are too wide for their slots, only every k-th one is labelled.
struct Chart {
  std::string title;
  std::string x_label;
  std::string y_label;
  // Log-scale y. Refused (not clamped) when any value is <= 0; lower error whiskers that reach
  // below the axis are cut at its bottom (drawn without a cap).
  bool log_y = false;
  std::vector<std::string> categories;
  std::vector<double> x;
  std::vector<Series> series;
  int width = 800;   // pixels
  int height = 500;  // pixels

  // Empty when the chart can be drawn, else a one-line reason: no series, no x, lengths that
  // do not match the x, NaN or infinite numbers, negative errors, bars on numeric x,
  // non-positive values on a log axis, sizes outside [200, 10000] x [150, 10000].
  std::string Validate() const;
  // Throws InputError with Validate()'s reason when it is not empty.
  void Check() const;
};

// Which images WriteChart renders; the JSON data file is always written.
enum class ChartFormats : unsigned {
  kPng = 1u << 0,
  kSvg = 1u << 1,
  kPngAndSvg = kPng | kSvg,
};
constexpr ChartFormats operator|(ChartFormats a, ChartFormats b) {
  return static_cast<ChartFormats>(static_cast<unsigned>(a) | static_cast<unsigned>(b));
}
// True when `set` includes every format in `format`.
constexpr bool Includes(ChartFormats set, ChartFormats format) {
  return (static_cast<unsigned>(set) & static_cast<unsigned>(format)) ==
         static_cast<unsigned>(format);
}

// Writes <path>.png and/or <path>.svg, and <path>.json holding the chart's data (the suffixes
// are appended, so "fig.3" gives "fig.3.png"). All files are rendered in memory first, then each
// is written atomically. Throws InputError ("path: reason") for a chart that fails Validate(),
// IoError naming the file when the folder is missing or a write fails.
void WriteChart(const Chart& chart, const std::filesystem::path& path_without_extension,
                ChartFormats formats);

// The in-memory renderings WriteChart writes, for callers that embed charts elsewhere.
// Each calls Check() first.
std::string RenderPng(const Chart& chart);
std::string RenderSvg(const Chart& chart);
std::string ChartDataJson(const Chart& chart);

}  // namespace sextant::plot
