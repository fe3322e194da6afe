// Drawing a Chart with cairo: layout (margins from measured text), "nice" axes, bars, lines,
// error bars and a legend above the plot area. The same drawing goes to an image surface (PNG)
// and an SVG surface.
#include <cairo-svg.h>
#include <cairo.h>
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "sextant/core/error.h"
#include "sextant/plot/chart.h"

namespace sextant::plot {
namespace {

struct Rgb {
  double r, g, b;
};

constexpr Rgb Hex(unsigned rgb) {
  return {static_cast<double>((rgb >> 16) & 0xFFu) / 255.0,
          static_cast<double>((rgb >> 8) & 0xFFu) / 255.0,
          static_cast<double>(rgb & 0xFFu) / 255.0};
}

// Okabe & Ito's colour-blind-safe palette, ordered so that the first colours read best on white.
constexpr std::array<Rgb, 8> kPalette = {
    Hex(0x0072B2),  // blue
    Hex(0xE69F00),  // orange
    Hex(0x009E73),  // bluish green
    Hex(0xD55E00),  // vermillion
    Hex(0xCC79A7),  // reddish purple
    Hex(0x56B4E9),  // sky blue
    Hex(0xF0E442),  // yellow
    Hex(0x000000),  // black
};
constexpr Rgb kInk = Hex(0x222222);
constexpr Rgb kGrid = Hex(0xE3E3E3);
constexpr Rgb kErrorInk = Hex(0x333333);

constexpr const char* kFontFamily = "sans-serif";
constexpr double kTitleSize = 16;
constexpr double kLabelSize = 14;
constexpr double kTickSize = 12;
constexpr double kLegendSize = 12;
constexpr double kPad = 10;
constexpr double kTickLength = 5;
constexpr double kMarkerRadius = 3.5;

enum class Marker { kCircle, kSquare, kTriangleUp, kDiamond, kTriangleDown };
constexpr std::array<Marker, 5> kMarkers = {Marker::kCircle, Marker::kSquare, Marker::kTriangleUp,
                                            Marker::kDiamond, Marker::kTriangleDown};

void SetColour(cairo_t* cr, const Rgb& c) { cairo_set_source_rgb(cr, c.r, c.g, c.b); }

void SetFont(cairo_t* cr, double size, bool bold = false) {
  cairo_select_font_face(cr, kFontFamily, CAIRO_FONT_SLANT_NORMAL,
                         bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size);
}

double TextWidth(cairo_t* cr, const std::string& text) {
  cairo_text_extents_t extents;
  cairo_text_extents(cr, text.c_str(), &extents);
  return extents.x_advance;
}

// Height of a line of text in the current font.
double LineHeight(cairo_t* cr) {
  cairo_font_extents_t extents;
  cairo_font_extents(cr, &extents);
  return extents.ascent + extents.descent;
}

enum class VAlign { kTop, kMiddle, kBottom };

// Draws `text` with its anchor at (x, y): halign 0 = left edge, 0.5 = centre, 1 = right edge;
// the vertical anchor is the font's line box, so labels in one row share a baseline.
void DrawText(cairo_t* cr, const std::string& text, double x, double y, double halign,
              VAlign valign) {
  cairo_font_extents_t font;
  cairo_font_extents(cr, &font);
  double baseline = y;
  switch (valign) {
    case VAlign::kTop:
      baseline = y + font.ascent;
      break;
    case VAlign::kMiddle:
      baseline = y + (font.ascent - font.descent) / 2;
      break;
    case VAlign::kBottom:
      baseline = y - font.descent;
      break;
  }
  cairo_move_to(cr, x - halign * TextWidth(cr, text), baseline);
  cairo_show_text(cr, text.c_str());
}

// A 1-px line looks crisp when it runs along the middle of a pixel row or column.
double Crisp(double v) { return std::floor(v) + 0.5; }

// "1.2e+06" -> "1.2e6", "5e-05" -> "5e-5".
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

// A tick label with as many decimals as the tick step needs.
std::string FormatTick(double value, double step) {
  if (value == 0) return "0";
  if (std::abs(value) >= 1e6 || step < 1e-4) {
    return CompactExponent(fmt::format("{:.3g}", value));
  }
  const int decimals = std::max(0, -static_cast<int>(std::floor(std::log10(step) + 1e-9)));
  return fmt::format("{:.{}f}", value, decimals);
}

// The smallest step of 1, 2 or 5 times a power of ten that covers [lo, hi] with whole steps
// in at most `max_intervals` intervals.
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

struct Axis {
  double lo = 0;
  double hi = 1;
  bool log = false;
  std::vector<double> major;
  std::vector<std::string> labels;  // one per major tick
  std::vector<double> minor;        // unlabelled small ticks (log axes)

  // 0 at lo, 1 at hi; non-positive values on a log axis map below 0.
  double Unit(double v) const {
    if (log) {
      if (v <= 0) return -1;
      return (std::log10(v) - std::log10(lo)) / (std::log10(hi) - std::log10(lo));
    }
    return (v - lo) / (hi - lo);
  }
};

// A linear axis covering [lo, hi] whose ends are ticks, at most max_intervals + 1 of them.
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

std::string FormatPowerOfTen(double value, int exponent) {
  if (exponent >= -3 && exponent <= 4) return FormatTick(value, std::pow(10.0, exponent));
  return CompactExponent(fmt::format("{:g}", value));
}

// A log axis from a power of ten below lo to one above hi (lo > 0), labelled at decades (and at
// 2 and 5 times them when the axis spans at most two decades).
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

double ErrorAt(const Series& s, std::size_t i) { return s.errors.empty() ? 0.0 : s.errors[i]; }

// Tops of stacked segments: positive values stack upwards from 0, negative ones downwards.
// stack_base[k][i] is where series k's segment starts at point i.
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

struct LegendItem {
  std::size_t series;
  double width;
};

struct Layout {
  double left, top, right, bottom;  // the plot area
  double title_y;
  std::vector<std::vector<LegendItem>> legend_rows;
  double legend_top, legend_row_height;
  std::size_t category_label_stride = 1;
};

constexpr double kSwatchWidth = 22;
constexpr double kSwatchGap = 6;
constexpr double kLegendItemGap = 18;

Layout MakeLayout(cairo_t* cr, const Chart& chart, const Axis& y_axis, const Axis* x_axis) {
  const double width = chart.width;
  const double height = chart.height;
  Layout layout{};

  double top = kPad;
  if (!chart.title.empty()) {
    SetFont(cr, kTitleSize, true);
    layout.title_y = top;
    top += LineHeight(cr) + 6;
  }

  SetFont(cr, kTickSize);
  const double tick_height = LineHeight(cr);
  double y_tick_width = 0;
  for (const std::string& label : y_axis.labels) {
    y_tick_width = std::max(y_tick_width, TextWidth(cr, label));
  }
  double right_overhang = 0;
  if (x_axis != nullptr && !x_axis->labels.empty()) {
    right_overhang = TextWidth(cr, x_axis->labels.back()) / 2;
  }
  SetFont(cr, kLabelSize);
  const double label_height = LineHeight(cr);

  layout.left =
      kPad + (chart.y_label.empty() ? 0 : label_height + 8) + y_tick_width + kTickLength + 4;
  layout.right = width - std::max(2 * kPad, right_overhang + kPad);

  // Legend rows above the plot area, wrapped to its width, so they never cover data.
  SetFont(cr, kLegendSize);
  layout.legend_row_height = LineHeight(cr) + 4;
  const double legend_width = layout.right - layout.left;
  std::vector<LegendItem> row;
  double row_width = 0;
  for (std::size_t k = 0; k < chart.series.size(); ++k) {
    if (chart.series[k].name.empty()) continue;
    const double item = kSwatchWidth + kSwatchGap + TextWidth(cr, chart.series[k].name);
    const double needed = row.empty() ? item : row_width + kLegendItemGap + item;
    if (!row.empty() && needed > legend_width) {
      layout.legend_rows.push_back(std::move(row));
      row.clear();
      row_width = item;
    } else {
      row_width = needed;
    }
    row.push_back({k, item});
  }
  if (!row.empty()) layout.legend_rows.push_back(std::move(row));
  layout.legend_top = top;
  top += static_cast<double>(layout.legend_rows.size()) * layout.legend_row_height;
  layout.top = top + (layout.legend_rows.empty() ? 4 : 8);

  layout.bottom = height - kPad - (chart.x_label.empty() ? 0 : label_height + 6) - tick_height -
                  kTickLength - 4;

  if (!chart.categories.empty()) {
    SetFont(cr, kTickSize);
    double widest = 0;
    for (const std::string& c : chart.categories) widest = std::max(widest, TextWidth(cr, c));
    const double slot = (layout.right - layout.left) / static_cast<double>(chart.categories.size());
    layout.category_label_stride =
        std::max<std::size_t>(1, static_cast<std::size_t>(std::ceil((widest + 6) / slot)));
  }
  return layout;
}

void DrawMarker(cairo_t* cr, Marker marker, double x, double y, double r) {
  switch (marker) {
    case Marker::kCircle:
      cairo_new_sub_path(cr);
      cairo_arc(cr, x, y, r, 0, 2 * std::numbers::pi);
      break;
    case Marker::kSquare:
      cairo_rectangle(cr, x - r * 0.9, y - r * 0.9, 1.8 * r, 1.8 * r);
      break;
    case Marker::kTriangleUp:
    case Marker::kTriangleDown: {
      const double s = marker == Marker::kTriangleUp ? 1 : -1;
      const double q = r * 1.25;
      cairo_move_to(cr, x, y - s * q);
      cairo_line_to(cr, x + q * 0.87, y + s * q * 0.5);
      cairo_line_to(cr, x - q * 0.87, y + s * q * 0.5);
      cairo_close_path(cr);
      break;
    }
    case Marker::kDiamond:
      cairo_move_to(cr, x, y - r * 1.3);
      cairo_line_to(cr, x + r * 1.3, y);
      cairo_line_to(cr, x, y + r * 1.3);
      cairo_line_to(cr, x - r * 1.3, y);
      cairo_close_path(cr);
      break;
  }
  cairo_fill(cr);
}

// A whisker from y_low to y_high with caps; no low cap when the whisker was cut at the axis.
void DrawErrorBar(cairo_t* cr, double x, double y_low, double y_high, double cap, bool low_cap) {
  cairo_set_line_width(cr, 1.2);
  cairo_move_to(cr, x, y_low);
  cairo_line_to(cr, x, y_high);
  if (low_cap) {
    cairo_move_to(cr, x - cap / 2, y_low);
    cairo_line_to(cr, x + cap / 2, y_low);
  }
  cairo_move_to(cr, x - cap / 2, y_high);
  cairo_line_to(cr, x + cap / 2, y_high);
  cairo_stroke(cr);
}

void Draw(cairo_t* cr, const Chart& chart) {
  const std::size_t points = chart.categories.empty() ? chart.x.size() : chart.categories.size();
  const bool categorical = !chart.categories.empty();
  const std::vector<std::vector<double>> stack_bases = StackBases(chart, points);
  const Axis y_axis = MakeYAxis(chart, stack_bases);
  Axis x_axis;
  if (!categorical) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const double v : chart.x) lo = std::min(lo, v), hi = std::max(hi, v);
    for (const Series& s : chart.series) {
      for (const double v : s.x) {
        if (!std::isnan(v)) lo = std::min(lo, v), hi = std::max(hi, v);
      }
    }
    x_axis = LinearAxis(lo, hi, 8);
  }
  const Layout layout = MakeLayout(cr, chart, y_axis, categorical ? nullptr : &x_axis);
  const double plot_width = layout.right - layout.left;
  const double plot_height = layout.bottom - layout.top;

  // Pixel rows for y values, clamped so that whiskers below a log axis stop at its bottom.
  const auto py = [&](double v) {
    return layout.bottom - std::clamp(y_axis.Unit(v), 0.0, 1.02) * plot_height;
  };
  const double slot = categorical ? plot_width / static_cast<double>(points) : 0;
  // Numeric x keeps a margin inside the axes so that end points do not sit on the y spine.
  const double x_inset = std::min(12.0, plot_width * 0.02);
  const auto x_of = [&](double x) {
    return layout.left + x_inset + x_axis.Unit(x) * (plot_width - 2 * x_inset);
  };
  const auto px = [&](std::size_t i) {
    if (categorical) return layout.left + (static_cast<double>(i) + 0.5) * slot;
    return x_of(chart.x[i]);
  };

  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);

  // Horizontal grid at the major y ticks.
  SetColour(cr, kGrid);
  cairo_set_line_width(cr, 1);
  for (const double v : y_axis.major) {
    const double y = Crisp(py(v));
    if (y >= Crisp(layout.bottom) - 0.5) continue;
    cairo_move_to(cr, layout.left, y);
    cairo_line_to(cr, layout.right, y);
  }
  cairo_stroke(cr);

  // Bars: one slot per bar series plus one shared by all stacked series, side by side.
  std::vector<int> bar_slot(chart.series.size(), -1);
  int slots = 0;
  int stacked_slot = -1;
  for (std::size_t k = 0; k < chart.series.size(); ++k) {
    if (chart.series[k].kind == SeriesKind::kBars) {
      bar_slot[k] = slots++;
    } else if (chart.series[k].kind == SeriesKind::kStackedBars) {
      if (stacked_slot < 0) stacked_slot = slots++;
      bar_slot[k] = stacked_slot;
    }
  }
  const double group_width = slot * 0.8;
  const double bar_width = slots > 0 ? group_width / slots : 0;
  const double bar_gap = bar_width > 8 ? 1 : 0;
  const auto bar_centre = [&](std::size_t i, int s) {
    return px(i) - group_width / 2 + (s + 0.5) * bar_width;
  };
  const auto base_y = [&](double base) {
    return y_axis.log && base <= 0 ? layout.bottom : py(base);
  };
  for (std::size_t k = 0; k < chart.series.size(); ++k) {
    const Series& s = chart.series[k];
    if (!IsBar(s.kind)) continue;
    SetColour(cr, kPalette[k % kPalette.size()]);
    for (std::size_t i = 0; i < points; ++i) {
      const double base = s.kind == SeriesKind::kStackedBars ? stack_bases[k][i] : 0.0;
      const double y0 = std::round(base_y(base));
      const double y1 = std::round(py(base + s.values[i]));
      const double c = bar_centre(i, bar_slot[k]);
      const double x0 = std::round(c - bar_width / 2 + bar_gap / 2);
      const double x1 = std::max(x0 + 1, std::round(c + bar_width / 2 - bar_gap / 2));
      if (y0 == y1) continue;
      cairo_rectangle(cr, x0, std::min(y0, y1), x1 - x0, std::abs(y1 - y0));
    }
    cairo_fill(cr);
  }
  const auto error_bar = [&](double x, double value, double error, double cap) {
    DrawErrorBar(cr, x, py(value - error), py(value + error), cap,
                 y_axis.Unit(value - error) >= -1e-9);
  };
  SetColour(cr, kErrorInk);
  for (std::size_t k = 0; k < chart.series.size(); ++k) {
    const Series& s = chart.series[k];
    if (!IsBar(s.kind) || s.errors.empty()) continue;
    for (std::size_t i = 0; i < points; ++i) {
      if (s.errors[i] <= 0) continue;
      const double top =
          (s.kind == SeriesKind::kStackedBars ? stack_bases[k][i] : 0.0) + s.values[i];
      error_bar(bar_centre(i, bar_slot[k]), top, s.errors[i], std::min(bar_width * 0.5, 10.0));
    }
  }

  // Lines with markers and error bars in the series colour; each line has its own marker.
  std::vector<std::size_t> marker_of(chart.series.size(), 0);
  for (std::size_t k = 0, n = 0; k < chart.series.size(); ++k) {
    if (chart.series[k].kind == SeriesKind::kLine) marker_of[k] = n++;
  }
  for (std::size_t k = 0; k < chart.series.size(); ++k) {
    const Series& s = chart.series[k];
    if (s.kind != SeriesKind::kLine) continue;
    const Rgb& colour = kPalette[k % kPalette.size()];
    SetColour(cr, colour);
    const auto sx = [&](std::size_t i) { return s.x.empty() ? px(i) : x_of(s.x[i]); };
    const std::size_t n = s.values.size();
    const auto gap = [&](std::size_t i) {
      return std::isnan(s.values[i]) || (!s.x.empty() && std::isnan(s.x[i]));
    };
    if (!s.errors.empty()) {
      for (std::size_t i = 0; i < n; ++i) {
        if (s.errors[i] <= 0 || gap(i)) continue;
        error_bar(sx(i), s.values[i], s.errors[i], 7);
      }
    }
    cairo_set_line_width(cr, s.markers ? 2 : 1.5);
    bool drawing = false;
    for (std::size_t i = 0; i < n; ++i) {
      if (gap(i)) {  // the line breaks
        drawing = false;
        continue;
      }
      if (!drawing) {
        cairo_move_to(cr, sx(i), py(s.values[i]));
        // A point between two gaps still shows, as a dot.
        cairo_line_to(cr, sx(i) + 0.01, py(s.values[i]));
        drawing = true;
      } else {
        cairo_line_to(cr, sx(i), py(s.values[i]));
      }
    }
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
    cairo_stroke(cr);
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
    const Marker marker = kMarkers[marker_of[k] % kMarkers.size()];
    for (std::size_t i = 0; i < n && s.markers; ++i) {
      if (!gap(i)) DrawMarker(cr, marker, sx(i), py(s.values[i]), kMarkerRadius);
    }
  }

  // Axes: left and bottom spines, a zero line when y crosses zero.
  SetColour(cr, kInk);
  cairo_set_line_width(cr, 1);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_SQUARE);
  const double spine_x = Crisp(layout.left) - 1;
  const double spine_y = Crisp(layout.bottom);
  cairo_move_to(cr, spine_x, Crisp(layout.top));
  cairo_line_to(cr, spine_x, spine_y);
  cairo_line_to(cr, Crisp(layout.right), spine_y);
  cairo_stroke(cr);
  if (!y_axis.log && y_axis.lo < 0 && y_axis.hi > 0) {
    cairo_set_source_rgb(cr, 0.55, 0.55, 0.55);
    cairo_move_to(cr, layout.left, Crisp(py(0)));
    cairo_line_to(cr, layout.right, Crisp(py(0)));
    cairo_stroke(cr);
    SetColour(cr, kInk);
  }
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);

  // Y ticks and labels.
  SetFont(cr, kTickSize);
  for (std::size_t t = 0; t < y_axis.major.size(); ++t) {
    const double y = Crisp(py(y_axis.major[t]));
    cairo_move_to(cr, spine_x, y);
    cairo_line_to(cr, spine_x - kTickLength, y);
    cairo_stroke(cr);
    DrawText(cr, y_axis.labels[t], spine_x - kTickLength - 3, py(y_axis.major[t]), 1,
             VAlign::kMiddle);
  }
  for (const double v : y_axis.minor) {
    const double y = Crisp(py(v));
    cairo_move_to(cr, spine_x, y);
    cairo_line_to(cr, spine_x - kTickLength * 0.6, y);
  }
  cairo_stroke(cr);

  // X ticks and labels.
  const double x_label_top = spine_y + kTickLength + 3;
  if (categorical) {
    for (std::size_t i = 0; i < points; i += layout.category_label_stride) {
      const double x = Crisp(px(i));
      cairo_move_to(cr, x, spine_y);
      cairo_line_to(cr, x, spine_y + kTickLength);
      cairo_stroke(cr);
      DrawText(cr, chart.categories[i], px(i), x_label_top, 0.5, VAlign::kTop);
    }
  } else {
    for (std::size_t t = 0; t < x_axis.major.size(); ++t) {
      const double xv = x_of(x_axis.major[t]);
      cairo_move_to(cr, Crisp(xv), spine_y);
      cairo_line_to(cr, Crisp(xv), spine_y + kTickLength);
      cairo_stroke(cr);
      DrawText(cr, x_axis.labels[t], xv, x_label_top, 0.5, VAlign::kTop);
    }
  }

  // Axis labels and title.
  SetFont(cr, kLabelSize);
  if (!chart.x_label.empty()) {
    DrawText(cr, chart.x_label, (layout.left + layout.right) / 2, chart.height - kPad, 0.5,
             VAlign::kBottom);
  }
  if (!chart.y_label.empty()) {
    cairo_save(cr);
    cairo_translate(cr, kPad, (layout.top + layout.bottom) / 2);
    cairo_rotate(cr, -std::numbers::pi / 2);
    DrawText(cr, chart.y_label, 0, 0, 0.5, VAlign::kTop);
    cairo_restore(cr);
  }
  if (!chart.title.empty()) {
    SetFont(cr, kTitleSize, true);
    DrawText(cr, chart.title, (layout.left + layout.right) / 2, layout.title_y, 0.5, VAlign::kTop);
  }

  // Legend, centred above the plot area.
  SetFont(cr, kLegendSize);
  for (std::size_t r = 0; r < layout.legend_rows.size(); ++r) {
    const std::vector<LegendItem>& row = layout.legend_rows[r];
    double row_width = 0;
    for (const LegendItem& item : row) row_width += item.width;
    row_width += kLegendItemGap * static_cast<double>(row.size() - 1);
    double x = (layout.left + layout.right - row_width) / 2;
    const double y_mid =
        layout.legend_top + (static_cast<double>(r) + 0.5) * layout.legend_row_height;
    for (const LegendItem& item : row) {
      const Series& s = chart.series[item.series];
      SetColour(cr, kPalette[item.series % kPalette.size()]);
      if (IsBar(s.kind)) {
        cairo_rectangle(cr, std::round(x + 3), std::round(y_mid - 6), kSwatchWidth - 6, 12);
        cairo_fill(cr);
      } else {
        cairo_set_line_width(cr, 2);
        cairo_move_to(cr, x, y_mid);
        cairo_line_to(cr, x + kSwatchWidth, y_mid);
        cairo_stroke(cr);
        if (s.markers) {
          DrawMarker(cr, kMarkers[marker_of[item.series] % kMarkers.size()], x + kSwatchWidth / 2,
                     y_mid, kMarkerRadius);
        }
      }
      SetColour(cr, kInk);
      DrawText(cr, s.name, x + kSwatchWidth + kSwatchGap, y_mid, 0, VAlign::kMiddle);
      x += item.width + kLegendItemGap;
    }
  }
}

using CairoPtr = std::unique_ptr<cairo_t, decltype(&cairo_destroy)>;
using SurfacePtr = std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)>;

cairo_status_t AppendToString(void* closure, const unsigned char* data, unsigned int length) {
  static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
  return CAIRO_STATUS_SUCCESS;
}

void CheckStatus(cairo_status_t status, const char* what) {
  if (status != CAIRO_STATUS_SUCCESS) {
    throw InputError(
        fmt::format("cannot render chart ({}): {}", what, cairo_status_to_string(status)));
  }
}

void DrawOn(cairo_surface_t* surface, const Chart& chart) {
  CheckStatus(cairo_surface_status(surface), "surface");
  const CairoPtr cr(cairo_create(surface), &cairo_destroy);
  Draw(cr.get(), chart);
  CheckStatus(cairo_status(cr.get()), "drawing");
}

}  // namespace

std::string RenderPng(const Chart& chart) {
  chart.Check();
  const SurfacePtr surface(
      cairo_image_surface_create(CAIRO_FORMAT_RGB24, chart.width, chart.height),
      &cairo_surface_destroy);
  DrawOn(surface.get(), chart);
  cairo_surface_flush(surface.get());
  std::string png;
  CheckStatus(cairo_surface_write_to_png_stream(surface.get(), &AppendToString, &png), "PNG");
  return png;
}

std::string RenderSvg(const Chart& chart) {
  chart.Check();
  std::string svg;
  {
    const SurfacePtr surface(
        cairo_svg_surface_create_for_stream(&AppendToString, &svg, chart.width, chart.height),
        &cairo_surface_destroy);
    cairo_svg_surface_set_document_unit(surface.get(), CAIRO_SVG_UNIT_PX);
    DrawOn(surface.get(), chart);
    cairo_surface_finish(surface.get());
    CheckStatus(cairo_surface_status(surface.get()), "SVG");
  }
  return svg;
}

}  // namespace sextant::plot
