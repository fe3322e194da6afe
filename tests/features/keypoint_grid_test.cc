#include "sextant/features/keypoint_grid.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <limits>
#include <random>
#include <utility>
#include <vector>

#include "sextant/testing/alloc_counter.h"

namespace sextant {
namespace {

constexpr int kWidth = 64, kHeight = 48;

Keypoint At(float x, float y) {
  Keypoint k;
  k.x = x;
  k.y = y;
  return k;
}

// Random positions over the image and a little beyond, plus points exactly on cell borders
// (cells start at multiples of the cell size minus half a pixel), on the image edges and at its
// corners, and repeated positions.
std::vector<Keypoint> TestPoints(double cell, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> x(-2.0f, kWidth + 1.0f), y(-2.0f, kHeight + 1.0f);
  std::vector<Keypoint> points;
  for (int i = 0; i < 300; ++i) points.push_back(At(x(rng), y(rng)));
  for (int c = 0; c * cell < kWidth + cell; ++c) {
    const auto border = static_cast<float>(c * cell - 0.5);
    points.push_back(At(border, y(rng)));
    points.push_back(At(x(rng), border));
    points.push_back(At(border, border));
  }
  for (float ex : {-0.5f, 0.0f, kWidth - 1.0f, kWidth - 0.5f}) {
    for (float ey : {-0.5f, 0.0f, kHeight - 1.0f, kHeight - 0.5f}) points.push_back(At(ex, ey));
  }
  points.push_back(points[7]);
  points.push_back(points[7]);
  return points;
}

std::vector<std::pair<std::uint32_t, double>> BruteForceWithin(const std::vector<Keypoint>& points,
                                                               double x, double y, double radius) {
  std::vector<std::pair<std::uint32_t, double>> within;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const double dx = points[i].x - x, dy = points[i].y - y;
    const double d2 = dx * dx + dy * dy;
    if (d2 <= radius * radius) within.emplace_back(static_cast<std::uint32_t>(i), d2);
  }
  return within;
}

TEST(KeypointGridTest, ForEachWithinFindsWhatBruteForceFinds) {
  for (const double cell : {1.0, 2.5, 6.0, 20.0}) {
    const std::vector<Keypoint> points = TestPoints(cell, static_cast<std::uint32_t>(cell * 10));
    const KeypointGrid grid(points, kWidth, kHeight, cell);
    ASSERT_EQ(grid.size(), points.size());
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> x(-3.0, kWidth + 3.0), y(-3.0, kHeight + 3.0);
    std::vector<std::pair<double, double>> queries;
    for (int i = 0; i < 300; ++i) queries.emplace_back(x(rng), y(rng));
    // Queries on the keypoints themselves, so that points at exactly the radius come up.
    for (std::size_t i = 0; i < points.size(); i += 5)
      queries.emplace_back(points[i].x, points[i].y);
    std::size_t found_any = 0;
    for (const auto& [qx, qy] : queries) {
      for (const double radius : {cell, cell / 2, 0.0}) {
        std::vector<std::pair<std::uint32_t, double>> found;
        grid.ForEachWithin(qx, qy, radius,
                           [&](std::uint32_t i, double d2) { found.emplace_back(i, d2); });
        std::sort(found.begin(), found.end());
        EXPECT_EQ(found, BruteForceWithin(points, qx, qy, radius))
            << "cell " << cell << " radius " << radius << " at (" << qx << ", " << qy << ")";
        found_any += !found.empty();
      }
    }
    EXPECT_GT(found_any, queries.size() / 2) << "cell " << cell;
  }
}

TEST(KeypointGridTest, ARadiusOfExactlyTheDistanceIncludesThePoint) {
  const std::vector<Keypoint> points = {At(10, 10), At(13, 14)};  // 5 px apart
  const KeypointGrid grid(points, kWidth, kHeight, 5);
  std::vector<std::uint32_t> found;
  grid.ForEachWithin(10, 10, 5, [&](std::uint32_t i, double) { found.push_back(i); });
  EXPECT_EQ(found, (std::vector<std::uint32_t>{0, 1}));
  found.clear();
  grid.ForEachWithin(10, 10, 4.999, [&](std::uint32_t i, double) { found.push_back(i); });
  EXPECT_EQ(found, (std::vector<std::uint32_t>{0}));
}

TEST(KeypointGridTest, KeypointsOfOneCellComeInIndexOrder) {
  const std::vector<Keypoint> points = {At(5, 5), At(30, 30), At(5.5f, 5), At(4, 4.5f)};
  const KeypointGrid grid(points, kWidth, kHeight, 10);
  std::vector<std::uint32_t> found;
  grid.ForEachWithin(5, 5, 10, [&](std::uint32_t i, double) { found.push_back(i); });
  EXPECT_EQ(found, (std::vector<std::uint32_t>{0, 2, 3}));
}

TEST(KeypointGridTest, NearestKeepsTheLowestIndexOnTies) {
  // Indices 1 and 3 are both 2 px from (20, 20); 0 is farther, 2 is out of range.
  const std::vector<Keypoint> points = {At(23, 20), At(22, 20), At(40, 40), At(18, 20)};
  const KeypointGrid grid(points, kWidth, kHeight, 4);
  EXPECT_EQ(grid.Nearest(20, 20, 4), 1);
  EXPECT_EQ(grid.Nearest(20, 20, 2), 1);  // at exactly the radius
  EXPECT_EQ(grid.Nearest(20, 20, 1.5), -1);
  EXPECT_EQ(grid.Nearest(22.9, 20, 4), 0);
  const std::vector<Keypoint> reversed = {At(18, 20), At(22, 20)};
  EXPECT_EQ(KeypointGrid(reversed, kWidth, kHeight, 4).Nearest(20, 20, 4), 0);
}

TEST(KeypointGridTest, NearestMatchesBruteForce) {
  const std::vector<Keypoint> points = TestPoints(3, 11);
  const KeypointGrid grid(points, kWidth, kHeight, 3);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> x(-1.0, kWidth), y(-1.0, kHeight);
  int found = 0;
  for (int q = 0; q < 500; ++q) {
    const double qx = x(rng), qy = y(rng);
    std::int32_t expected = -1;
    double best = 9;  // radius 3, squared
    for (std::size_t i = 0; i < points.size(); ++i) {
      const double dx = points[i].x - qx, dy = points[i].y - qy;
      if (dx * dx + dy * dy < best || (expected < 0 && dx * dx + dy * dy == best)) {
        best = dx * dx + dy * dy;
        expected = static_cast<std::int32_t>(i);
      }
    }
    EXPECT_EQ(grid.Nearest(qx, qy, 3), expected) << "at (" << qx << ", " << qy << ")";
    found += expected >= 0;
  }
  EXPECT_GT(found, 100);
}

TEST(KeypointGridTest, FarOffQueriesAndAnEmptyGridFindNothing) {
  KeypointGrid empty;
  EXPECT_EQ(empty.Nearest(1, 1, 1), -1);
  const std::vector<Keypoint> none;
  empty.Build(none, kWidth, kHeight, 4);
  EXPECT_EQ(empty.Nearest(1, 1, 4), -1);
  // Index 2 lies far right of the image, in the clamped last column.
  const std::vector<Keypoint> points = {At(0, 0), At(kWidth - 1, kHeight - 1), At(kWidth + 20, 5)};
  const KeypointGrid grid(points, kWidth, kHeight, 4);
  EXPECT_EQ(grid.Nearest(-1e30, 1e30, 4), -1);
  EXPECT_EQ(grid.Nearest(std::numeric_limits<double>::quiet_NaN(), 0, 4), -1);
  EXPECT_EQ(grid.Nearest(kWidth, kHeight, 4), 1);
  EXPECT_EQ(grid.Nearest(kWidth + 22, 5, 4), 2);
  EXPECT_EQ(grid.Nearest(1e30, 5, 4), -1);
}

TEST(KeypointGridTest, RebuildingWithinTheReservedCapacityAllocatesNothing) {
  const std::vector<Keypoint> many = TestPoints(2, 1), few = TestPoints(8, 2);
  KeypointGrid grid;
  grid.Reserve(many.size(), kWidth, kHeight, 2);
  const testing::ThreadAllocations allocations;
  grid.Build(few, kWidth, kHeight, 8);
  grid.Build(many, kWidth, kHeight, 2);  // the finest grid reserved, and the most points
  grid.Build(few, kWidth, kHeight, 8);
  std::int32_t sum = grid.Nearest(10, 10, 8) + grid.Nearest(30, 20, 8);
  grid.ForEachWithin(10, 10, 8, [&](std::uint32_t i, double) { sum += static_cast<int>(i); });
  EXPECT_EQ(allocations.count(), 0u);
  EXPECT_GT(sum, 0);
  EXPECT_EQ(grid.size(), few.size());
}

}  // namespace
}  // namespace sextant
