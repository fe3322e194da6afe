#include "transform_history.h"

#include <gtest/gtest.h>

#include "sextant/testing/pose_matchers.h"

namespace sextant::dds::internal {
namespace {

using sextant::testing::IsNearPose;

Rigid3 Yaw(double radians, double x) {
  return {Eigen::Quaterniond(Eigen::AngleAxisd(radians, Eigen::Vector3d::UnitZ())), {x, 0, 0}};
}

TEST(TransformHistoryTest, InterpolatesBetweenTheTwoAroundTheStamp) {
  TransformHistory h;
  EXPECT_FALSE(h.Lookup(0, 1000));
  h.Add(1000, Yaw(0.0, 0.0));
  h.Add(2000, Yaw(0.4, 2.0));
  h.Add(3000, Yaw(0.8, 4.0));
  EXPECT_THAT(*h.Lookup(1500, 0), IsNearPose(Yaw(0.2, 1.0), 1e-12, 1e-12));
  EXPECT_THAT(*h.Lookup(2750, 0), IsNearPose(Yaw(0.7, 3.5), 1e-12, 1e-12));
  EXPECT_THAT(*h.Lookup(1000, 0), IsNearPose(Yaw(0.0, 0.0), 1e-12, 1e-12));
  EXPECT_FALSE(h.Lookup(999, 1000)) << "before the oldest";
  EXPECT_THAT(*h.Lookup(3400, 500), IsNearPose(Yaw(0.8, 4.0), 1e-12, 1e-12)) << "held";
  EXPECT_FALSE(h.Lookup(3600, 500)) << "beyond the margin";
}

TEST(TransformHistoryTest, KeepsTheNewestAndIgnoresOlderStamps) {
  TransformHistory h;
  for (std::int64_t i = 0; i < 100; ++i) h.Add(i * 10, Yaw(0, static_cast<double>(i)));
  EXPECT_EQ(h.size(), TransformHistory::kCapacity);
  EXPECT_FALSE(h.Lookup(0, 0)) << "the oldest were overwritten";
  EXPECT_THAT(*h.Lookup(990, 0), IsNearPose(Yaw(0, 99.0), 1e-12, 1e-12));
  EXPECT_FALSE(h.Lookup(995, 0)) << "after the newest, no margin";
  EXPECT_THAT(*h.Lookup(985, 0), IsNearPose(Yaw(0, 98.5), 1e-12, 1e-12));
  h.Add(500, Yaw(0, -1));  // out of order: dropped
  EXPECT_THAT(*h.Lookup(990, 0), IsNearPose(Yaw(0, 99.0), 1e-12, 1e-12));
  h.Add(990, Yaw(0, 7));  // the same stamp again: replaces
  EXPECT_THAT(*h.Lookup(990, 0), IsNearPose(Yaw(0, 7.0), 1e-12, 1e-12));
}

}  // namespace
}  // namespace sextant::dds::internal
