#include "layout.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "style.h"

namespace sextant::plot {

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

}  // namespace sextant::plot
