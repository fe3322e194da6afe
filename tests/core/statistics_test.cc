#include "sextant/core/statistics.h"

#include <gtest/gtest.h>

#include <cmath>

namespace sextant {
namespace {

TEST(MedianTest, OddCountIsTheMiddleValue) { EXPECT_EQ(Median({5, 1, 3}), 3); }

TEST(MedianTest, EvenCountIsTheMeanOfTheTwoMiddleValues) { EXPECT_EQ(Median({4, 1, 3, 2}), 2.5); }

TEST(MedianTest, EmptyIsNaN) { EXPECT_TRUE(std::isnan(Median({}))); }

TEST(PercentileTest, NearestRankOfTenValues) {
  const std::vector<double> v{10, 9, 8, 7, 6, 5, 4, 3, 2, 1};
  EXPECT_EQ(Percentile(v, 0), 1);
  EXPECT_EQ(Percentile(v, 50), 6);  // index 5 of the sorted values
  EXPECT_EQ(Percentile(v, 90), 10);
  EXPECT_EQ(Percentile(v, 99), 10);
  EXPECT_EQ(Percentile(v, 100), 10);
}

TEST(PercentileTest, EmptyIsZero) { EXPECT_EQ(Percentile({}, 99), 0); }

}  // namespace
}  // namespace sextant
