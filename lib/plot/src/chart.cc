// Chart validation, the JSON data file and WriteChart (rendering lives in render.cc).
#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <vector>

#include "sextant/core/atomic_file.h"
#include "sextant/core/error.h"
#include "sextant/plot/chart.h"

namespace sextant::plot {
namespace {

const char* KindName(SeriesKind kind) {
  switch (kind) {
    case SeriesKind::kBars:
      return "bars";
    case SeriesKind::kStackedBars:
      return "stacked_bars";
    case SeriesKind::kLine:
      return "line";
  }
  return "unknown";
}

std::string SeriesLabel(const Series& s, std::size_t k) {
  return s.name.empty() ? fmt::format("series {}", k) : fmt::format("series {} '{}'", k, s.name);
}

// Empty when every number is finite, else "what i is NaN" / "... infinite".
std::string CheckFinite(const std::vector<double>& numbers, const std::string& what) {
  for (std::size_t i = 0; i < numbers.size(); ++i) {
    if (std::isnan(numbers[i])) return fmt::format("{} {} is NaN", what, i);
    if (std::isinf(numbers[i])) return fmt::format("{} {} is infinite", what, i);
  }
  return {};
}

}  // namespace

std::string Chart::Validate() const {
  if (width < 200 || width > 10000 || height < 150 || height > 10000) {
    return fmt::format("chart size {}x{} is outside [200, 10000] x [150, 10000]", width, height);
  }
  if (series.empty()) return "chart has no series";
  bool all_own_x = true;
  for (const Series& s : series) all_own_x = all_own_x && !s.x.empty();
  if (categories.empty() && x.empty() && !all_own_x) {
    return "chart has neither categories nor x values";
  }
  if (!categories.empty() && !x.empty()) return "chart has both categories and x values";
  if (std::string bad = CheckFinite(x, "x value"); !bad.empty()) return bad;
  bool any_point = false;
  for (std::size_t k = 0; k < series.size(); ++k) {
    const Series& s = series[k];
    const std::string label = SeriesLabel(s, k);
    if (!s.x.empty() && (s.kind != SeriesKind::kLine || !categories.empty())) {
      return fmt::format("{} has its own x, which only lines on numeric x can have", label);
    }
    for (std::size_t i = 0; i < s.x.size(); ++i) {  // a NaN x is a gap too
      if (std::isinf(s.x[i])) return fmt::format("{} x value {} is infinite", label, i);
    }
    const std::size_t points =
        !s.x.empty() ? s.x.size() : (categories.empty() ? x.size() : categories.size());
    const char* axis = !s.x.empty()         ? "own x values"
                       : categories.empty() ? "x values"
                                            : "categories";
    if (s.values.size() != points) {
      return fmt::format("{} has {} values for {} {}", label, s.values.size(), points, axis);
    }
    if (!s.errors.empty() && s.errors.size() != points) {
      return fmt::format("{} has {} errors for {} {}", label, s.errors.size(), points, axis);
    }
    // A line's NaN is a gap; other numbers must be finite.
    for (std::size_t i = 0; i < s.values.size(); ++i) {
      const double v = s.values[i];
      if (std::isinf(v)) return fmt::format("{} value {} is infinite", label, i);
      if (std::isnan(v) && s.kind != SeriesKind::kLine) {
        return fmt::format("{} value {} is NaN", label, i);
      }
      any_point = any_point || (!std::isnan(v) && (s.x.empty() || !std::isnan(s.x[i])));
    }
    if (std::string bad = CheckFinite(s.errors, label + " error"); !bad.empty()) return bad;
    for (std::size_t i = 0; i < s.errors.size(); ++i) {
      if (s.errors[i] < 0) return fmt::format("{} error {} is negative", label, i);
    }
    if (s.kind != SeriesKind::kLine && categories.empty()) {
      return fmt::format("{} is drawn as bars, which need categories, not numeric x", label);
    }
    if (log_y) {
      for (std::size_t i = 0; i < s.values.size(); ++i) {
        if (s.values[i] <= 0) {  // false for a gap (NaN)
          return fmt::format("{} value {} is {}, which a log-scale y axis cannot show", label, i,
                             s.values[i]);
        }
      }
    }
  }
  if (!any_point) return "chart has no value to draw (every value is a gap)";
  return {};
}

void Chart::Check() const {
  if (std::string reason = Validate(); !reason.empty()) throw InputError(reason);
}

std::string ChartDataJson(const Chart& chart) {
  chart.Check();
  nlohmann::ordered_json json;
  json["title"] = chart.title;
  json["x_label"] = chart.x_label;
  json["y_label"] = chart.y_label;
  json["log_y"] = chart.log_y;
  if (!chart.categories.empty()) {
    json["categories"] = chart.categories;
  } else {
    json["x"] = chart.x;
  }
  json["series"] = nlohmann::ordered_json::array();
  for (const Series& s : chart.series) {
    nlohmann::ordered_json entry;
    entry["name"] = s.name;
    entry["kind"] = KindName(s.kind);
    if (!s.x.empty()) entry["x"] = s.x;
    entry["values"] = s.values;  // a gap (NaN) is written as null
    if (!s.errors.empty()) entry["errors"] = s.errors;
    json["series"].push_back(std::move(entry));
  }
  json["width"] = chart.width;
  json["height"] = chart.height;
  // nlohmann writes doubles in their shortest round-trip form: parsing gives back the same bits.
  return json.dump(2) + "\n";
}

void WriteChart(const Chart& chart, const std::filesystem::path& path_without_extension,
                ChartFormats formats) {
  if (std::string reason = chart.Validate(); !reason.empty()) {
    ThrowInputError(path_without_extension, reason);
  }
  const std::filesystem::path folder = path_without_extension.has_parent_path()
                                           ? path_without_extension.parent_path()
                                           : std::filesystem::path(".");
  std::error_code error;
  if (!std::filesystem::is_directory(folder, error)) {
    throw IoError(fmt::format("cannot write chart {}: folder {} does not exist",
                              path_without_extension.string(), folder.string()));
  }

  // Render everything before writing anything, so that a rendering failure leaves no files.
  struct Output {
    std::filesystem::path path;
    std::string bytes;
  };
  std::vector<Output> outputs;
  const std::string base = path_without_extension.string();
  if (Includes(formats, ChartFormats::kPng)) outputs.push_back({base + ".png", RenderPng(chart)});
  if (Includes(formats, ChartFormats::kSvg)) outputs.push_back({base + ".svg", RenderSvg(chart)});
  outputs.push_back({base + ".json", ChartDataJson(chart)});
  for (const Output& output : outputs) {
    WriteFileAtomically(output.path, [&](std::ostream& out) {
      out.write(output.bytes.data(), static_cast<std::streamsize>(output.bytes.size()));
    });
  }
}

}  // namespace sextant::plot
