#include "axis.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace sextant::plot {
namespace {

std::string FormatPowerOfTen(double value, int exponent) {
  if (exponent >= -3 && exponent <= 4) return FormatTick(value, std::pow(10.0, exponent));
  return CompactExponent(fmt::format("{:g}", value));
}

double ErrorAt(const Series& s, std::size_t i) { return s.errors.empty() ? 0.0 : s.errors[i]; }

}  // namespace

double Axis::Unit(double v) const {
  if (log) {
    if (v <= 0) return -1;
    return (std::log10(v) - std::log10(lo)) / (std::log10(hi) - std::log10(lo));
  }
  return (v - lo) / (hi - lo);
}

std::string CompactExponent(std::string text) {
  const std::size_t e = text.find('e');
  if (e == std::string::npos) return text;
  std::string mantissa = text.substr(0, e);
  std::string exponent = text.substr(e + 1);
  std::string sign;
  if (!exponent.empty() && (exponent[0] == '+' || exponent[0] == '-')) {
    if (exponent[0] == '-') sign = "-";
    exponent.erase(0, 1);
  }
  exponent.erase(0, std::min(exponent.find_first_not_of('0'), exponent.size() - 1));
  return mantissa + "e" + sign + exponent;
}

std::string FormatTick(double value, double step) {
  if (value == 0) return "0";
  if (std::abs(value) >= 1e6 || step < 1e-4) {
    return CompactExponent(fmt::format("{:.3g}", value));
  }
  const int decimals = std::max(0, -static_cast<int>(std::floor(std::log10(step) + 1e-9)));
  return fmt::format("{:.{}f}", value, decimals);
}

double NiceStep(double lo, double hi, int max_intervals) {
  const auto intervals = [&](double step) {
    return std::ceil(hi / step - 1e-9) - std::floor(lo / step + 1e-9);
  };
  double decade = std::pow(10.0, std::floor(std::log10((hi - lo) / max_intervals)));
  for (;; decade *= 10) {
    for (const double m : {1.0, 2.0, 5.0}) {
      if (intervals(m * decade) <= max_intervals) return m * decade;
    }
  }
}

Axis LinearAxis(double lo, double hi, int max_intervals) {
  if (!(hi > lo)) {
    if (lo == 0) {
      hi = 1;  // all zero: show the positive unit range, as for empty histograms
    } else {
      const double pad = std::abs(lo) * 0.5;
      lo -= pad;
      hi += pad;
    }
  }
  const double step = NiceStep(lo, hi, max_intervals);
  Axis axis;
  axis.lo = std::floor(lo / step + 1e-9) * step;
  axis.hi = std::ceil(hi / step - 1e-9) * step;
  for (int i = 0;; ++i) {
    double v = axis.lo + i * step;
    if (v > axis.hi + step * 1e-6) break;
    if (std::abs(v) < step * 1e-9) v = 0;
    axis.major.push_back(v);
    axis.labels.push_back(FormatTick(v, step));
  }
  return axis;
}

Axis LogAxis(double lo, double hi) {
  int first = static_cast<int>(std::floor(std::log10(lo) + 1e-9));
  int last = static_cast<int>(std::ceil(std::log10(hi) - 1e-9));
  if (last <= first) last = first + 1;
  const int stride = std::max(1, (last - first + 7) / 8);
  last = first + (last - first + stride - 1) / stride * stride;
  Axis axis;
  axis.log = true;
  axis.lo = std::pow(10.0, first);
  axis.hi = std::pow(10.0, last);
  const bool label_2_5 = last - first <= 2;
  for (int e = first; e <= last; e += stride) {
    const double decade = std::pow(10.0, e);
    axis.major.push_back(decade);
    axis.labels.push_back(FormatPowerOfTen(decade, e));
    if (e == last || stride != 1) continue;
    for (int k = 2; k <= 9; ++k) {
      const double v = k * decade;
      if (label_2_5 && (k == 2 || k == 5)) {
        axis.major.push_back(v);
        axis.labels.push_back(FormatPowerOfTen(v, e));
      } else {
        axis.minor.push_back(v);
      }
    }
  }
  return axis;
}

bool IsBar(SeriesKind kind) {
  return kind == SeriesKind::kBars || kind == SeriesKind::kStackedBars;
}

std::vector<std::vector<double>> StackBases(const Chart& chart, std::size_t points) {
  std::vector<std::vector<double>> bases(chart.series.size());
  std::vector<double> up(points, 0.0);
  std::vector<double> down(points, 0.0);
  for (std::size_t k = 0; k < chart.series.size(); ++k) {
    const Series& s = chart.series[k];
    if (s.kind != SeriesKind::kStackedBars) continue;
    bases[k].resize(points);
    for (std::size_t i = 0; i < points; ++i) {
      double& cursor = s.values[i] >= 0 ? up[i] : down[i];
      bases[k][i] = cursor;
      cursor += s.values[i];
    }
  }
  return bases;
}

Axis MakeYAxis(const Chart& chart, const std::vector<std::vector<double>>& stack_bases) {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -lo;
  bool bars = false;
  const auto include = [&](double v) {
    if (chart.log_y && v <= 0) return;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  };
  for (std::size_t k = 0; k < chart.series.size(); ++k) {
    const Series& s = chart.series[k];
    bars = bars || IsBar(s.kind);
    for (std::size_t i = 0; i < s.values.size(); ++i) {
      if (std::isnan(s.values[i]) || (!s.x.empty() && std::isnan(s.x[i]))) continue;  // a gap
      const double top =
          s.kind == SeriesKind::kStackedBars ? stack_bases[k][i] + s.values[i] : s.values[i];
      include(top);
      include(top + ErrorAt(s, i));
      include(top - ErrorAt(s, i));
    }
  }
  if (chart.log_y) {
    // Bars grow from the bottom of the axis: keep the smallest one visibly taller than nothing.
    return LogAxis(bars ? lo / 2 : lo, hi);
  }
  if (bars) {
    lo = std::min(lo, 0.0);
    hi = std::max(hi, 0.0);
  }
  return LinearAxis(lo, hi, 7);
}

Axis MakeXAxis(const Chart& chart) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const double v : chart.x) lo = std::min(lo, v), hi = std::max(hi, v);
  for (const Series& s : chart.series) {
    for (const double v : s.x) {
      if (!std::isnan(v)) lo = std::min(lo, v), hi = std::max(hi, v);
    }
  }
  return LinearAxis(lo, hi, 8);
}

}  // namespace sextant::plot
