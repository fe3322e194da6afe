// The pure axis code behind the charts: nice steps, tick labels, linear and log axes, and the
// ranges a chart's series need.
#include "axis.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace sextant::plot {
namespace {

using ::testing::ElementsAre;

TEST(NiceStep, TakesTheSmallestOneTwoOrFiveStepThatFits) {
  EXPECT_DOUBLE_EQ(NiceStep(0, 10, 7), 2);   // 1 needs 10 intervals
  EXPECT_DOUBLE_EQ(NiceStep(0, 10, 10), 1);  // exactly max_intervals
  EXPECT_DOUBLE_EQ(NiceStep(-3, 17, 8), 5);  // 2 needs 11 once the ends are rounded out
  EXPECT_DOUBLE_EQ(NiceStep(0, 1, 5), 0.2);
  EXPECT_DOUBLE_EQ(NiceStep(0, 3e6, 4), 1e6);
}

TEST(LinearAxis, EndsOnTicksThatCoverTheRange) {
  const Axis axis = LinearAxis(0.3, 9.2, 7);
  EXPECT_FALSE(axis.log);
  EXPECT_DOUBLE_EQ(axis.lo, 0);
  EXPECT_DOUBLE_EQ(axis.hi, 10);
  EXPECT_THAT(axis.labels, ElementsAre("0", "2", "4", "6", "8", "10"));
  EXPECT_TRUE(axis.minor.empty());
}

TEST(LinearAxis, ATickNearZeroIsExactlyZero) {
  // -0.4 + 2 x 0.2 is 5.6e-17 in doubles.
  const Axis axis = LinearAxis(-0.3, 0.25, 5);
  ASSERT_EQ(axis.major.size(), 5u);
  EXPECT_EQ(axis.major[2], 0.0);
  EXPECT_THAT(axis.labels, ElementsAre("-0.4", "-0.2", "0", "0.2", "0.4"));
}

TEST(LinearAxis, AnEmptyRangeWidens) {
  const Axis zero = LinearAxis(0, 0, 7);  // all zero: the positive unit range
  EXPECT_DOUBLE_EQ(zero.lo, 0);
  EXPECT_DOUBLE_EQ(zero.hi, 1);
  EXPECT_THAT(zero.labels, ElementsAre("0", "0.2", "0.4", "0.6", "0.8", "1.0"));
  const Axis five = LinearAxis(5, 5, 7);
  EXPECT_LT(five.lo, 5);
  EXPECT_GT(five.hi, 5);
}

TEST(LinearAxis, RandomRangesGetFewEvenTicksOfANiceStep) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> exponent(-6, 8), unit(-1, 1);
  for (int trial = 0; trial < 500; ++trial) {
    const double scale = std::pow(10.0, exponent(rng));
    double lo = unit(rng) * scale, hi = unit(rng) * scale;
    if (lo > hi) std::swap(lo, hi);
    const int max_intervals = 3 + trial % 6;
    const Axis axis = LinearAxis(lo, hi, max_intervals);
    ASSERT_GE(axis.major.size(), 2u);
    ASSERT_LE(axis.major.size(), static_cast<std::size_t>(max_intervals) + 1);
    ASSERT_EQ(axis.labels.size(), axis.major.size());
    const double step = axis.major[1] - axis.major[0];
    EXPECT_LE(axis.lo, lo + step * 1e-6);
    EXPECT_GE(axis.hi, hi - step * 1e-6);
    EXPECT_NEAR(axis.major.front(), axis.lo, step * 1e-6);
    EXPECT_NEAR(axis.major.back(), axis.hi, step * 1e-6);
    // The step is 1, 2 or 5 times a power of ten.
    const double mantissa = step / std::pow(10.0, std::floor(std::log10(step) + 1e-9));
    EXPECT_TRUE(std::abs(mantissa - 1) < 1e-6 || std::abs(mantissa - 2) < 1e-6 ||
                std::abs(mantissa - 5) < 1e-6)
        << "step " << step << " for [" << lo << ", " << hi << "]";
    for (std::size_t t = 1; t < axis.major.size(); ++t) {
      EXPECT_NEAR(axis.major[t] - axis.major[t - 1], step, step * 1e-6);
    }
  }
}

TEST(FormatTick, UsesTheDecimalsOfTheStepAndCompactExponents) {
  EXPECT_EQ(FormatTick(0, 0.5), "0");
  EXPECT_EQ(FormatTick(3, 1), "3");
  EXPECT_EQ(FormatTick(2.5, 0.5), "2.5");
  EXPECT_EQ(FormatTick(100, 20), "100");
  EXPECT_EQ(FormatTick(0.25, 0.05), "0.25");
  EXPECT_EQ(FormatTick(1234567, 1e5), "1.23e6");
  EXPECT_EQ(FormatTick(5e-5, 1e-5), "5e-5");
}

TEST(CompactExponent, DropsThePlusSignAndLeadingZeros) {
  EXPECT_EQ(CompactExponent("1.2e+06"), "1.2e6");
  EXPECT_EQ(CompactExponent("5e-05"), "5e-5");
  EXPECT_EQ(CompactExponent("1.5e-100"), "1.5e-100");
  EXPECT_EQ(CompactExponent("2e+00"), "2e0");
  EXPECT_EQ(CompactExponent("42"), "42");
}

TEST(LogAxis, LabelsDecadesWithMinorTicksBetween) {
  const Axis axis = LogAxis(0.5, 300);
  EXPECT_TRUE(axis.log);
  EXPECT_DOUBLE_EQ(axis.lo, 0.1);
  EXPECT_DOUBLE_EQ(axis.hi, 1000);
  EXPECT_THAT(axis.labels, ElementsAre("0.1", "1", "10", "100", "1000"));
  EXPECT_EQ(axis.minor.size(), 4u * 8u);  // 2..9 in each of the four decades
}

TEST(LogAxis, ANarrowAxisAlsoLabelsTwoAndFive) {
  const Axis axis = LogAxis(1, 50);
  EXPECT_THAT(axis.major, ElementsAre(1, 2, 5, 10, 20, 50, 100));
  EXPECT_THAT(axis.labels, ElementsAre("1", "2", "5", "10", "20", "50", "100"));
  EXPECT_EQ(axis.minor.size(), 12u);
}

TEST(LogAxis, AWideAxisLabelsEveryOtherDecadeWithoutMinorTicks) {
  const Axis axis = LogAxis(1e-3, 1e12);
  ASSERT_EQ(axis.major.size(), 9u);  // 1e-3, 1e-1, ..., 1e13
  EXPECT_DOUBLE_EQ(axis.major.back(), 1e13);
  EXPECT_EQ(axis.labels.front(), "0.001");
  EXPECT_EQ(axis.labels.back(), "1e13");
  EXPECT_TRUE(axis.minor.empty());
}

TEST(LogAxis, OneValueSpansADecade) {
  const Axis axis = LogAxis(10, 10);
  EXPECT_DOUBLE_EQ(axis.lo, 10);
  EXPECT_DOUBLE_EQ(axis.hi, 100);
}

TEST(Axis, UnitMapsTheEndsToZeroAndOne) {
  const Axis linear = LinearAxis(0, 10, 5);
  EXPECT_DOUBLE_EQ(linear.Unit(0), 0);
  EXPECT_DOUBLE_EQ(linear.Unit(5), 0.5);
  EXPECT_DOUBLE_EQ(linear.Unit(10), 1);
  const Axis log = LogAxis(1, 100);
  EXPECT_DOUBLE_EQ(log.Unit(10), 0.5);
  EXPECT_DOUBLE_EQ(log.Unit(100), 1);
  EXPECT_LT(log.Unit(0), 0);
}

TEST(StackBases, StackPositiveUpAndNegativeDown) {
  Chart chart;
  chart.categories = {"a", "b"};
  chart.series = {StackedBarSeries("first", {2, -1}), BarSeries("apart", {9, 9}),
                  StackedBarSeries("second", {3, -2})};
  const auto bases = StackBases(chart, 2);
  ASSERT_EQ(bases.size(), 3u);
  EXPECT_THAT(bases[0], ElementsAre(0, 0));
  EXPECT_TRUE(bases[1].empty());  // plain bars do not stack
  EXPECT_THAT(bases[2], ElementsAre(2, -1));
  const Axis y = MakeYAxis(chart, bases);
  EXPECT_LE(y.lo, -3);
  EXPECT_GE(y.hi, 9);
}

TEST(MakeYAxis, BarsIncludeZeroAndLinesDoNot) {
  Chart bars;
  bars.categories = {"a", "b"};
  bars.series = {BarSeries("", {3, 7})};
  const Axis with_zero = MakeYAxis(bars, StackBases(bars, 2));
  EXPECT_DOUBLE_EQ(with_zero.lo, 0);
  EXPECT_DOUBLE_EQ(with_zero.hi, 7);

  Chart lines;
  lines.categories = {"a", "b", "c"};
  const double nan = std::numeric_limits<double>::quiet_NaN();
  lines.series = {LineSeries("", {10, nan, 20}, {1, 0, 5})};  // the error bar reaches 25
  const Axis y = MakeYAxis(lines, StackBases(lines, 3));
  EXPECT_DOUBLE_EQ(y.lo, 5);
  EXPECT_DOUBLE_EQ(y.hi, 25);
}

TEST(MakeYAxis, LogBarsStartBelowTheSmallestBar) {
  Chart chart;
  chart.log_y = true;
  chart.categories = {"a", "b"};
  chart.series = {BarSeries("", {4, 40})};
  const Axis y = MakeYAxis(chart, StackBases(chart, 2));
  EXPECT_TRUE(y.log);
  EXPECT_DOUBLE_EQ(y.lo, 1);  // from 4 / 2
  EXPECT_DOUBLE_EQ(y.hi, 100);
}

TEST(MakeXAxis, CoversTheChartsAndTheSeriesOwnXButNotGaps) {
  Chart chart;
  chart.x = {1, 4};
  chart.series = {LineSeries("", {1, 2}),
                  XYLineSeries("", {0.5, std::numeric_limits<double>::quiet_NaN(), 9}, {1, 2, 3})};
  const Axis x = MakeXAxis(chart);
  EXPECT_DOUBLE_EQ(x.lo, 0);
  EXPECT_DOUBLE_EQ(x.hi, 10);
}

}  // namespace
}  // namespace sextant::plot
