#include "sextant/plot/chart.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>

#include "sextant/core/error.h"
#include "sextant/testing/data.h"

namespace sextant::plot {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

Chart Labelled(const std::string& title, const std::string& x_label, const std::string& y_label) {
  Chart chart;
  chart.title = title;
  chart.x_label = x_label;
  chart.y_label = y_label;
  return chart;
}

Chart TwoBarChart() {
  Chart chart = Labelled("Tall and zero", "bin", "count");
  chart.categories = {"tall", "zero"};
  chart.series.push_back(BarSeries("counts", {10, 0}));
  return chart;
}

// Pixels whose channels differ clearly: the palette colours, never the black/grey/white ink.
int CountColouredPixels(const cv::Mat& image, int x0, int x1, int y0, int y1) {
  int count = 0;
  for (int y = y0; y < y1; ++y) {
    for (int x = x0; x < x1; ++x) {
      const cv::Vec3b p = image.at<cv::Vec3b>(y, x);
      const int high = std::max({p[0], p[1], p[2]});
      const int low = std::min({p[0], p[1], p[2]});
      if (high - low > 40) ++count;
    }
  }
  return count;
}

TEST(WriteChart, BarChartWritesPngSvgAndJson) {
  const sextant::testing::ScratchDir scratch;
  WriteChart(TwoBarChart(), scratch / "bars", ChartFormats::kPngAndSvg);
  ASSERT_TRUE(fs::exists(scratch / "bars.png"));
  ASSERT_TRUE(fs::exists(scratch / "bars.svg"));
  ASSERT_TRUE(fs::exists(scratch / "bars.json"));

  const cv::Mat image = cv::imread((scratch / "bars.png").string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image.cols, 800);
  EXPECT_EQ(image.rows, 500);

  const std::string svg = testing::ReadFile(scratch / "bars.svg");
  EXPECT_THAT(svg, HasSubstr("<svg"));
  EXPECT_THAT(svg, HasSubstr("</svg>"));
  EXPECT_THAT(svg, HasSubstr("800px"));
}

TEST(WriteChart, PngHasTheRequestedSize) {
  const sextant::testing::ScratchDir scratch;
  Chart chart = TwoBarChart();
  chart.width = 640;
  chart.height = 360;
  WriteChart(chart, scratch / "small", ChartFormats::kPng);
  const cv::Mat image = cv::imread((scratch / "small.png").string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image.cols, 640);
  EXPECT_EQ(image.rows, 360);
  EXPECT_FALSE(fs::exists(scratch / "small.svg"));
  EXPECT_TRUE(fs::exists(scratch / "small.json"));
}

TEST(WriteChart, TallBarIsColouredAndZeroBarIsNot) {
  const sextant::testing::ScratchDir scratch;
  WriteChart(TwoBarChart(), scratch / "bars", ChartFormats::kPng);
  const cv::Mat image = cv::imread((scratch / "bars.png").string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty());
  // Two categories split the plot area in halves; stay below the title and legend rows.
  const int y0 = image.rows / 5;
  const int y1 = image.rows * 9 / 10;
  const int tall = CountColouredPixels(image, 0, image.cols / 2, y0, y1);
  const int zero = CountColouredPixels(image, image.cols / 2, image.cols, y0, y1);
  EXPECT_GT(tall, 20000);  // about 230 x 330 px of bar
  EXPECT_EQ(zero, 0);
}

TEST(WriteChart, JsonHoldsTheInputNumbersExactly) {
  const sextant::testing::ScratchDir scratch;
  Chart chart = Labelled("Exact", "x", "y");
  chart.categories = {"a", "b", "c"};
  chart.series.push_back(
      BarSeries("thirds", {1.0 / 3, 0.1, 123456789.123456789}, {0.2, 1e-300, 7}));
  chart.series.push_back(StackedBarSeries("stack", {2, 4e-17, 5}));
  WriteChart(chart, scratch / "exact", ChartFormats::kSvg);

  const nlohmann::json json = nlohmann::json::parse(testing::ReadFile(scratch / "exact.json"));
  EXPECT_EQ(json.at("title"), "Exact");
  EXPECT_EQ(json.at("x_label"), "x");
  EXPECT_EQ(json.at("y_label"), "y");
  EXPECT_EQ(json.at("log_y"), false);
  EXPECT_EQ(json.at("categories").get<std::vector<std::string>>(), chart.categories);
  EXPECT_FALSE(json.contains("x"));
  ASSERT_EQ(json.at("series").size(), 2u);
  const nlohmann::json& first = json.at("series")[0];
  EXPECT_EQ(first.at("name"), "thirds");
  EXPECT_EQ(first.at("kind"), "bars");
  EXPECT_EQ(first.at("values").get<std::vector<double>>(), chart.series[0].values);
  EXPECT_EQ(first.at("errors").get<std::vector<double>>(), chart.series[0].errors);
  const nlohmann::json& second = json.at("series")[1];
  EXPECT_EQ(second.at("kind"), "stacked_bars");
  EXPECT_EQ(second.at("values").get<std::vector<double>>(), chart.series[1].values);
  EXPECT_FALSE(second.contains("errors"));
  EXPECT_EQ(json.at("width"), 800);
  EXPECT_EQ(json.at("height"), 500);
}

TEST(WriteChart, LineChartWithErrorBarsRenders) {
  const sextant::testing::ScratchDir scratch;
  Chart chart = Labelled("Localisation error", "query noise (px)", "median error (m)");
  chart.x = {0, 0.5, 1, 2, 4};
  chart.series.push_back(
      LineSeries("ours", {0.11, 0.13, 0.18, 0.29, 0.52}, {0.02, 0.03, 0.03, 0.05, 0.09}));
  chart.series.push_back(
      LineSeries("baseline", {0.15, 0.2, 0.31, 0.5, 0.93}, {0.03, 0.04, 0.06, 0.08, 0.2}));
  WriteChart(chart, scratch / "lines", ChartFormats::kPngAndSvg);
  const cv::Mat image = cv::imread((scratch / "lines.png").string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image.cols, 800);
  EXPECT_EQ(image.rows, 500);
  EXPECT_GT(CountColouredPixels(image, 0, image.cols, image.rows / 5, image.rows), 1000);
  const nlohmann::json json = nlohmann::json::parse(testing::ReadFile(scratch / "lines.json"));
  EXPECT_EQ(json.at("x").get<std::vector<double>>(), chart.x);
  EXPECT_EQ(json.at("series")[1].at("kind"), "line");
}

TEST(WriteChart, GroupedStackedAndLogChartsRender) {
  Chart grouped;
  grouped.categories = {"0-1", "1-2", "2-4", "4-8", "8+"};
  grouped.log_y = true;
  grouped.series.push_back(BarSeries("fountain", {1200, 800, 90, 12, 1}));
  grouped.series.push_back(BarSeries("herzjesu", {900, 650, 200, 40, 3}));
  grouped.series.push_back(LineSeries("mean", {1000, 700, 150, 25, 2}));
  const std::string png = RenderPng(grouped);
  const cv::Mat image =
      cv::imdecode(std::vector<unsigned char>(png.begin(), png.end()), cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image.cols, 800);

  Chart stacked;
  stacked.categories = {"a", "b"};
  stacked.series.push_back(StackedBarSeries("inliers", {5, 3}, {1, 1}));
  stacked.series.push_back(StackedBarSeries("outliers", {2, -1}));
  EXPECT_THAT(RenderSvg(stacked), HasSubstr("<svg"));
}

// A trajectory seen from above: lines through (x, y) points of their own, a NaN a gap. The
// left half holds a line, the right half only the gap between x = 5 and 10; JSON keeps the gap
// as null.
TEST(WriteChart, XYLinesWithGapsRender) {
  const sextant::testing::ScratchDir scratch;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Chart chart;
  chart.title = "Trajectory";
  chart.series.push_back(XYLineSeries("estimate", {0, 1, 2, 3, 4, 5, 10}, {0, 1, 0, 1, 0, nan, 0}));
  chart.series.push_back(XYLineSeries("truth", {0, 4}, {0.5, 0.5}));
  ASSERT_EQ(chart.Validate(), "");
  WriteChart(chart, scratch / "xy", ChartFormats::kPngAndSvg);
  const cv::Mat image = cv::imread((scratch / "xy.png").string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty());
  const int y0 = image.rows / 5, y1 = image.rows * 9 / 10;
  EXPECT_GT(CountColouredPixels(image, image.cols / 8, image.cols * 3 / 8, y0, y1), 200);
  EXPECT_EQ(CountColouredPixels(image, image.cols * 5 / 8, image.cols * 7 / 8, y0, y1), 0);
  const nlohmann::json json = nlohmann::json::parse(testing::ReadFile(scratch / "xy.json"));
  EXPECT_TRUE(json["series"][0]["values"][5].is_null());
  EXPECT_EQ(json["series"][1]["x"].size(), 2u);
}

TEST(ChartValidate, OwnXOnlyForLinesAndNotOnlyGaps) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Chart chart;
  chart.series.push_back(XYLineSeries("", {0, 1}, {nan, nan}));
  EXPECT_THAT(chart.Validate(), HasSubstr("no value to draw"));
  chart.series[0].values = {1, 2, 3};
  EXPECT_THAT(chart.Validate(), HasSubstr("3 values for 2 own x values"));
  chart = TwoBarChart();
  chart.series[0].x = {0, 1};
  EXPECT_THAT(chart.Validate(), HasSubstr("only lines on numeric x"));
}

TEST(ChartValidate, AcceptsAValidChart) { EXPECT_EQ(TwoBarChart().Validate(), ""); }

TEST(ChartValidate, RefusesMismatchedLengths) {
  Chart chart = TwoBarChart();
  chart.series[0].values.push_back(3);
  EXPECT_THAT(chart.Validate(), HasSubstr("3 values for 2 categories"));
  EXPECT_THROW(chart.Check(), InputError);

  chart = TwoBarChart();
  chart.series[0].errors = {1};
  EXPECT_THAT(chart.Validate(), HasSubstr("1 errors for 2 categories"));
}

TEST(ChartValidate, RefusesNanAndInfinity) {
  Chart chart = TwoBarChart();
  chart.series[0].values[1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT(chart.Validate(), HasSubstr("value 1 is NaN"));
  EXPECT_THROW(chart.Check(), InputError);

  chart = TwoBarChart();
  chart.series[0].errors = {1, std::numeric_limits<double>::infinity()};
  EXPECT_THAT(chart.Validate(), HasSubstr("error 1 is infinite"));

  chart = Chart{};
  chart.x = {0, std::nan("")};
  chart.series.push_back(LineSeries("", {1, 2}));
  EXPECT_THAT(chart.Validate(), HasSubstr("x value 1 is NaN"));
}

TEST(ChartValidate, RefusesEmptyAndOtherwiseUndrawableCharts) {
  EXPECT_THAT(Chart{}.Validate(), HasSubstr("no series"));
  Chart chart = TwoBarChart();
  chart.categories.clear();
  EXPECT_THAT(chart.Validate(), HasSubstr("neither categories nor x"));

  chart = TwoBarChart();
  chart.series[0].errors = {1, -1};
  EXPECT_THAT(chart.Validate(), HasSubstr("negative"));

  chart = TwoBarChart();
  chart.categories.clear();
  chart.x = {1, 2};
  EXPECT_THAT(chart.Validate(), HasSubstr("need categories"));

  chart = TwoBarChart();
  chart.width = 10;
  EXPECT_THAT(chart.Validate(), HasSubstr("size"));
}

TEST(ChartValidate, LogScaleRefusesNonPositiveValues) {
  Chart chart = TwoBarChart();
  chart.log_y = true;
  EXPECT_THAT(chart.Validate(), HasSubstr("log-scale"));
  chart.series[0].values[1] = 0.5;
  EXPECT_EQ(chart.Validate(), "");
}

TEST(WriteChart, InvalidChartNamesThePathAndWritesNothing) {
  const sextant::testing::ScratchDir scratch;
  Chart chart = TwoBarChart();
  chart.series[0].values[0] = std::nan("");
  const fs::path path = scratch / "broken";
  try {
    WriteChart(chart, path, ChartFormats::kPngAndSvg);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr(path.string()));
    EXPECT_THAT(e.what(), HasSubstr("NaN"));
  }
  EXPECT_TRUE(fs::is_empty(scratch.path()));
}

TEST(WriteChart, MissingFolderFailsNamingThePathAndLeavesNoTemporaryFile) {
  const sextant::testing::ScratchDir scratch;
  const fs::path path = scratch / "missing" / "chart";
  try {
    WriteChart(TwoBarChart(), path, ChartFormats::kPngAndSvg);
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_THAT(e.what(), HasSubstr(path.string()));
  }
  EXPECT_TRUE(fs::is_empty(scratch.path()));
}

TEST(WriteChart, FailedWriteNamesThePathAndLeavesNoTemporaryFile) {
  const sextant::testing::ScratchDir scratch;
  // A folder where the PNG should go: the final rename fails after the temporary was written.
  fs::create_directory(scratch / "chart.png");
  const fs::path path = scratch / "chart";
  EXPECT_THROW(
      {
        try {
          WriteChart(TwoBarChart(), path, ChartFormats::kPng);
        } catch (const IoError& e) {
          EXPECT_THAT(e.what(), HasSubstr((scratch / "chart.png").string()));
          throw;
        }
      },
      IoError);
  std::vector<std::string> left;
  for (const fs::directory_entry& entry : fs::directory_iterator(scratch.path())) {
    left.push_back(entry.path().filename().string());
  }
  EXPECT_THAT(left, ::testing::ElementsAre("chart.png"));
}

}  // namespace
}  // namespace sextant::plot
