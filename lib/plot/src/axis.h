// Axes of a chart, without drawing: the value ranges its series need, "nice" linear ticks
// (1, 2 or 5 times a power of ten) and log axes labelled at decades, with their tick labels.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "sextant/plot/chart.h"

namespace sextant::plot {

struct Axis {
  double lo = 0;
  double hi = 1;
  bool log = false;
  std::vector<double> major;
  std::vector<std::string> labels;  // one per major tick
  std::vector<double> minor;        // unlabelled small ticks (log axes)

  // 0 at lo, 1 at hi; non-positive values on a log axis map below 0.
  double Unit(double v) const;
};

// "1.2e+06" -> "1.2e6", "5e-05" -> "5e-5".
std::string CompactExponent(std::string text);

// A tick label with as many decimals as the tick step needs.
std::string FormatTick(double value, double step);

// The smallest step of 1, 2 or 5 times a power of ten that covers [lo, hi] with whole steps
// in at most `max_intervals` intervals.
double NiceStep(double lo, double hi, int max_intervals);

// A linear axis covering [lo, hi] whose ends are ticks, at most max_intervals + 1 of them.
Axis LinearAxis(double lo, double hi, int max_intervals);

// A log axis from a power of ten below lo to one above hi (lo > 0), labelled at decades (and at
// 2 and 5 times them when the axis spans at most two decades).
Axis LogAxis(double lo, double hi);

bool IsBar(SeriesKind kind);

// Tops of stacked segments: positive values stack upwards from 0, negative ones downwards.
// StackBases(...)[k][i] is where series k's segment starts at point i.
std::vector<std::vector<double>> StackBases(const Chart& chart, std::size_t points);

// The y axis that shows every value with its error bar (bars also show 0, or on a log axis a
// bottom below the smallest bar).
Axis MakeYAxis(const Chart& chart, const std::vector<std::vector<double>>& stack_bases);

// The numeric x axis over Chart::x and the series' own x.
Axis MakeXAxis(const Chart& chart);

}  // namespace sextant::plot
