// Where the parts of a chart go: margins from the measured tick and axis labels, legend rows
// wrapped above the plot area, and how many category labels fit.
#pragma once

#include <cairo.h>

#include <cstddef>
#include <vector>

#include "axis.h"
#include "sextant/plot/chart.h"

namespace sextant::plot {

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

// The layout for `chart` with these axes (x_axis null on categorical x), measured with the fonts
// of `cr`.
Layout MakeLayout(cairo_t* cr, const Chart& chart, const Axis& y_axis, const Axis* x_axis);

}  // namespace sextant::plot
