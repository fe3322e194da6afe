// Drawing a Chart with cairo: grid, bars, lines, error bars, axes and the legend, on an image
// surface (PNG) or an SVG surface. The axes come from axis.h, the positions from layout.h.
#include <cairo-svg.h>
#include <cairo.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "axis.h"
#include "layout.h"
#include "sextant/core/error.h"
#include "sextant/plot/chart.h"
#include "style.h"

namespace sextant::plot {
namespace {

// A 1-px line looks crisp when it runs along the middle of a pixel row or column.
double Crisp(double v) { return std::floor(v) + 0.5; }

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

// Where data lands on the surface: pixel columns for points and x values, rows for y values.
struct Frame {
  const Chart& chart;
  const Layout& layout;
  const Axis& y_axis;
  const Axis& x_axis;  // numeric x only
  bool categorical;
  std::size_t points;
  double plot_width, plot_height;
  double slot;     // categorical x: the width of one category
  double x_inset;  // numeric x keeps a margin inside the axes so that end points do not sit on
                   // the y spine

  // Pixel rows for y values, clamped so that whiskers below a log axis stop at its bottom.
  double Y(double v) const {
    return layout.bottom - std::clamp(y_axis.Unit(v), 0.0, 1.02) * plot_height;
  }
  double XOf(double x) const {
    return layout.left + x_inset + x_axis.Unit(x) * (plot_width - 2 * x_inset);
  }
  // The column of point i: its category's centre, or its Chart::x.
  double X(std::size_t i) const {
    if (categorical) return layout.left + (static_cast<double>(i) + 0.5) * slot;
    return XOf(chart.x[i]);
  }
};

void DrawErrorBarAt(cairo_t* cr, const Frame& f, double x, double value, double error, double cap) {
  DrawErrorBar(cr, x, f.Y(value - error), f.Y(value + error), cap,
               f.y_axis.Unit(value - error) >= -1e-9);
}

// Horizontal grid at the major y ticks.
void DrawGrid(cairo_t* cr, const Frame& f) {
  SetColour(cr, kGrid);
  cairo_set_line_width(cr, 1);
  for (const double v : f.y_axis.major) {
    const double y = Crisp(f.Y(v));
    if (y >= Crisp(f.layout.bottom) - 0.5) continue;
    cairo_move_to(cr, f.layout.left, y);
    cairo_line_to(cr, f.layout.right, y);
  }
  cairo_stroke(cr);
}

// Bars and their error bars: one slot per bar series plus one shared by all stacked series,
// side by side.
void DrawBars(cairo_t* cr, const Frame& f, const std::vector<std::vector<double>>& stack_bases) {
  const Chart& chart = f.chart;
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
  const double group_width = f.slot * 0.8;
  const double bar_width = slots > 0 ? group_width / slots : 0;
  const double bar_gap = bar_width > 8 ? 1 : 0;
  const auto bar_centre = [&](std::size_t i, int s) {
    return f.X(i) - group_width / 2 + (s + 0.5) * bar_width;
  };
  const auto base_y = [&](double base) {
    return f.y_axis.log && base <= 0 ? f.layout.bottom : f.Y(base);
  };
  for (std::size_t k = 0; k < chart.series.size(); ++k) {
    const Series& s = chart.series[k];
    if (!IsBar(s.kind)) continue;
    SetColour(cr, kPalette[k % kPalette.size()]);
    for (std::size_t i = 0; i < f.points; ++i) {
      const double base = s.kind == SeriesKind::kStackedBars ? stack_bases[k][i] : 0.0;
      const double y0 = std::round(base_y(base));
      const double y1 = std::round(f.Y(base + s.values[i]));
      const double c = bar_centre(i, bar_slot[k]);
      const double x0 = std::round(c - bar_width / 2 + bar_gap / 2);
      const double x1 = std::max(x0 + 1, std::round(c + bar_width / 2 - bar_gap / 2));
      if (y0 == y1) continue;
      cairo_rectangle(cr, x0, std::min(y0, y1), x1 - x0, std::abs(y1 - y0));
    }
    cairo_fill(cr);
  }
  SetColour(cr, kErrorInk);
  for (std::size_t k = 0; k < chart.series.size(); ++k) {
    const Series& s = chart.series[k];
    if (!IsBar(s.kind) || s.errors.empty()) continue;
    for (std::size_t i = 0; i < f.points; ++i) {
      if (s.errors[i] <= 0) continue;
      const double top =
          (s.kind == SeriesKind::kStackedBars ? stack_bases[k][i] : 0.0) + s.values[i];
      DrawErrorBarAt(cr, f, bar_centre(i, bar_slot[k]), top, s.errors[i],
                     std::min(bar_width * 0.5, 10.0));
    }
  }
}

// Each line series' marker: the lines take the markers in turn.
std::vector<std::size_t> LineMarkers(const Chart& chart) {
  std::vector<std::size_t> marker_of(chart.series.size(), 0);
  for (std::size_t k = 0, n = 0; k < chart.series.size(); ++k) {
    if (chart.series[k].kind == SeriesKind::kLine) marker_of[k] = n++;
  }
  return marker_of;
}

// Lines with markers and error bars in the series colour.
void DrawLines(cairo_t* cr, const Frame& f, const std::vector<std::size_t>& marker_of) {
  const Chart& chart = f.chart;
  for (std::size_t k = 0; k < chart.series.size(); ++k) {
    const Series& s = chart.series[k];
    if (s.kind != SeriesKind::kLine) continue;
    const Rgb& colour = kPalette[k % kPalette.size()];
    SetColour(cr, colour);
    const auto sx = [&](std::size_t i) { return s.x.empty() ? f.X(i) : f.XOf(s.x[i]); };
    const std::size_t n = s.values.size();
    const auto gap = [&](std::size_t i) {
      return std::isnan(s.values[i]) || (!s.x.empty() && std::isnan(s.x[i]));
    };
    if (!s.errors.empty()) {
      for (std::size_t i = 0; i < n; ++i) {
        if (s.errors[i] <= 0 || gap(i)) continue;
        DrawErrorBarAt(cr, f, sx(i), s.values[i], s.errors[i], 7);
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
        cairo_move_to(cr, sx(i), f.Y(s.values[i]));
        // A point between two gaps still shows, as a dot.
        cairo_line_to(cr, sx(i) + 0.01, f.Y(s.values[i]));
        drawing = true;
      } else {
        cairo_line_to(cr, sx(i), f.Y(s.values[i]));
      }
    }
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
    cairo_stroke(cr);
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
    const Marker marker = kMarkers[marker_of[k] % kMarkers.size()];
    for (std::size_t i = 0; i < n && s.markers; ++i) {
      if (!gap(i)) DrawMarker(cr, marker, sx(i), f.Y(s.values[i]), kMarkerRadius);
    }
  }
}

// Left and bottom spines, a zero line when y crosses zero, ticks and their labels.
void DrawAxes(cairo_t* cr, const Frame& f) {
  const Layout& layout = f.layout;
  const Axis& y_axis = f.y_axis;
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
    cairo_move_to(cr, layout.left, Crisp(f.Y(0)));
    cairo_line_to(cr, layout.right, Crisp(f.Y(0)));
    cairo_stroke(cr);
    SetColour(cr, kInk);
  }
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);

  SetFont(cr, kTickSize);
  for (std::size_t t = 0; t < y_axis.major.size(); ++t) {
    const double y = Crisp(f.Y(y_axis.major[t]));
    cairo_move_to(cr, spine_x, y);
    cairo_line_to(cr, spine_x - kTickLength, y);
    cairo_stroke(cr);
    DrawText(cr, y_axis.labels[t], spine_x - kTickLength - 3, f.Y(y_axis.major[t]), 1,
             VAlign::kMiddle);
  }
  for (const double v : y_axis.minor) {
    const double y = Crisp(f.Y(v));
    cairo_move_to(cr, spine_x, y);
    cairo_line_to(cr, spine_x - kTickLength * 0.6, y);
  }
  cairo_stroke(cr);

  const double x_label_top = spine_y + kTickLength + 3;
  if (f.categorical) {
    for (std::size_t i = 0; i < f.points; i += layout.category_label_stride) {
      const double x = Crisp(f.X(i));
      cairo_move_to(cr, x, spine_y);
      cairo_line_to(cr, x, spine_y + kTickLength);
      cairo_stroke(cr);
      DrawText(cr, f.chart.categories[i], f.X(i), x_label_top, 0.5, VAlign::kTop);
    }
  } else {
    for (std::size_t t = 0; t < f.x_axis.major.size(); ++t) {
      const double xv = f.XOf(f.x_axis.major[t]);
      cairo_move_to(cr, Crisp(xv), spine_y);
      cairo_line_to(cr, Crisp(xv), spine_y + kTickLength);
      cairo_stroke(cr);
      DrawText(cr, f.x_axis.labels[t], xv, x_label_top, 0.5, VAlign::kTop);
    }
  }
}

// Axis labels and title.
void DrawTitles(cairo_t* cr, const Chart& chart, const Layout& layout) {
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
}

// The legend, centred above the plot area.
void DrawLegend(cairo_t* cr, const Chart& chart, const Layout& layout,
                const std::vector<std::size_t>& marker_of) {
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

void Draw(cairo_t* cr, const Chart& chart) {
  const std::size_t points = chart.categories.empty() ? chart.x.size() : chart.categories.size();
  const bool categorical = !chart.categories.empty();
  const std::vector<std::vector<double>> stack_bases = StackBases(chart, points);
  const Axis y_axis = MakeYAxis(chart, stack_bases);
  const Axis x_axis = categorical ? Axis{} : MakeXAxis(chart);
  const Layout layout = MakeLayout(cr, chart, y_axis, categorical ? nullptr : &x_axis);
  const double plot_width = layout.right - layout.left;
  const Frame frame{chart,
                    layout,
                    y_axis,
                    x_axis,
                    categorical,
                    points,
                    plot_width,
                    layout.bottom - layout.top,
                    categorical ? plot_width / static_cast<double>(points) : 0,
                    std::min(12.0, plot_width * 0.02)};
  const std::vector<std::size_t> marker_of = LineMarkers(chart);

  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  DrawGrid(cr, frame);
  DrawBars(cr, frame, stack_bases);
  DrawLines(cr, frame, marker_of);
  DrawAxes(cr, frame);
  DrawTitles(cr, chart, layout);
  DrawLegend(cr, chart, layout, marker_of);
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
