#include <gtest/gtest.h>

#include <sstream>

#include "sextant/core/error.h"
#include "sextant/evaluation/tum_trajectory.h"
#include "sextant/testing/data.h"

namespace sextant {
namespace {

TEST(TumTrajectory, RoundTripsAndKeepsTheConvention) {
  sextant::testing::ScratchDir scratch;
  // TUM lines are world_from_cam: the camera centre is the translation.
  std::istringstream in(
      "# ground truth\n1.000000 1 2 3 0 0 0 1\n1.033333 1 2 3.5 0 0 0.7071067811865476 "
      "0.7071067811865476\n");
  const std::vector<TimedPose> poses = ReadTumTrajectory(in, "gt.txt");
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_DOUBLE_EQ(poses[0].timestamp, 1.0);
  EXPECT_LT((poses[1].cam_from_world.Centre() - Eigen::Vector3d(1, 2, 3.5)).norm(), 1e-12);
  WriteTumTrajectory(poses, scratch / "out.txt");
  EXPECT_TRUE(LooksLikeTumTrajectory(scratch / "out.txt"));
  const std::vector<TimedPose> again = ReadTumTrajectory(scratch / "out.txt");
  ASSERT_EQ(again.size(), 2u);
  EXPECT_LT(again[1].cam_from_world.rotation.angularDistance(poses[1].cam_from_world.rotation),
            1e-8);
}

TEST(TumTrajectory, ErrorsNameTheLine) {
  std::istringstream short_line("1.0 1 2 3 0 0 0 1\n2.0 1 2 3 0 0 0\n");
  try {
    ReadTumTrajectory(short_line, "gt.txt");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("gt.txt:2:"), std::string::npos) << e.what();
  }
  std::istringstream backwards("2.0 1 2 3 0 0 0 1\n1.0 1 2 3 0 0 0 1\n");
  EXPECT_THROW(ReadTumTrajectory(backwards, "gt.txt"), InputError);
}

TEST(TumTrajectory, AssociatesNearestWithinTheLimit) {
  std::vector<TimedPose> truth(5), estimates(3);
  for (int i = 0; i < 5; ++i) truth[static_cast<std::size_t>(i)].timestamp = i * 0.1;
  estimates[0].timestamp = 0.004;  // nearest 0.0
  estimates[1].timestamp = 0.296;  // nearest 0.3
  estimates[2].timestamp = 0.15;   // 50 ms from both: none
  const std::vector<int> match = AssociateByTime(estimates, truth, 0.02);
  EXPECT_EQ(match, (std::vector<int>{0, 3, -1}));
}

}  // namespace
}  // namespace sextant
