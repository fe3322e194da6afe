#include "sextant/evaluation/pose_list.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sstream>

#include "sextant/core/error.h"
#include "sextant/sfm/colmap.h"
#include "sextant/testing/data.h"
#include "sextant/testing/errors.h"
#include "sextant/testing/pose_matchers.h"

namespace sextant {
namespace {

std::string ErrorOf(const std::string& text) {
  std::istringstream in(text);
  return testing::InputErrorOf([&] { ReadPosedCameras(in, "cams.txt"); });
}

TEST(PosedCamerasTest, SharedListAgreesWithTheColmapModel) {
  const auto scene = testing::DataDir() / "strecha_fountain_P11_quarter";
  ASSERT_FALSE(scene.empty());
  const std::vector<PosedCamera> cams = ReadPosedCameras(scene / "cameras_w2c.txt");
  ASSERT_EQ(cams.size(), 11u);
  EXPECT_DOUBLE_EQ(cams[0].camera.cx, 379.7975);
  const Reconstruction rec = ReadColmap(scene / "colmap" / "sparse_bin");
  for (const PosedCamera& c : cams) {
    const Image* image = rec.FindImageByName(c.name);
    ASSERT_NE(image, nullptr) << c.name;
    EXPECT_THAT(image->cam_from_world, testing::IsNearPose(c.cam_from_world, 1e-9, 1e-9));
    EXPECT_NEAR(rec.cameras.at(image->camera_id).cx, c.camera.cx, 1e-9);
  }
}

TEST(PosedCamerasTest, RoundTrip) {
  testing::ScratchDir dir;
  std::vector<PosedCamera> cams = {
      {"a.png",
       {CameraModel::kPinhole, 640, 480, 500, 501, 319.5, 239.5},
       {Eigen::Quaterniond(0.9, 0.1, -0.3, 0.2).normalized(), {0.1, -2, 3}}}};
  WritePosedCameras(cams, dir / "c.txt");
  const auto back = ReadPosedCameras(dir / "c.txt");
  ASSERT_EQ(back.size(), 1u);
  EXPECT_EQ(back[0].name, "a.png");
  EXPECT_EQ(back[0].camera.fy, 501);
  EXPECT_TRUE(back[0].cam_from_world.rotation.isApprox(cams[0].cam_from_world.rotation, 1e-15));
  EXPECT_EQ(back[0].cam_from_world.translation, cams[0].cam_from_world.translation);
}

TEST(PosedCamerasTest, MalformedLinesNameFileLineAndWhat) {
  const std::string header = "# name w h fx fy cx cy skew qw qx qy qz tx ty tz\n";
  EXPECT_NE(ErrorOf(header + "a.png 640 480 500 500 320\n").find("cams.txt:2: expected"),
            std::string::npos);
  EXPECT_NE(
      ErrorOf(header + "a.png 640 480 500 500 320 240 0 1 0 0 0 0 0 nan\n").find("cams.txt:2"),
      std::string::npos);
  EXPECT_NE(ErrorOf(header + "a.png 640 480 500 500 320 240 0.5 1 0 0 0 0 0 0\n").find("skew"),
            std::string::npos);
  EXPECT_NE(ErrorOf(header + "a.png 640 480 500 500 320 240 0 0 0 0 0 0 0 0\n").find("zero norm"),
            std::string::npos);
  EXPECT_NE(ErrorOf("a.png 640 480 500 500 320 240 0 1 0 0 0 0 0 0\n"
                    "a.png 640 480 500 500 320 240 0 1 0 0 0 0 0 0\n")
                .find("cams.txt:2: image 'a.png' is listed twice"),
            std::string::npos);
  EXPECT_NE(ErrorOf("a.png 640 480 -5 500 320 240 0 1 0 0 0 0 0 0\n").find("focal"),
            std::string::npos);
  EXPECT_THROW(ReadPosedCameras("/nonexistent/cams.txt"), InputError);
}

TEST(PoseListTest, RoundTripsInColmapOrder) {
  testing::ScratchDir dir;
  const std::vector<PoseEntry> poses = {
      {3, {Eigen::Quaterniond(0.9, 0.1, -0.3, 0.2).normalized(), {0.1, -2, 3}}, 2, "q 1.png"}};
  WritePoseList(poses, dir / "poses.txt");
  EXPECT_FALSE(HasNoDataLines(dir / "poses.txt"));
  const std::vector<PoseEntry> back = ReadPoseList(dir / "poses.txt");
  ASSERT_EQ(back.size(), 1u);
  EXPECT_EQ(back[0].id, 3u);
  EXPECT_EQ(back[0].camera_id, 2u);
  EXPECT_EQ(back[0].name, "q 1.png");  // the rest of the line, spaces and all
  EXPECT_THAT(back[0].cam_from_world, testing::IsNearPose(poses[0].cam_from_world, 1e-15, 1e-15));
  // QW first on the line, as COLMAP writes it.
  std::istringstream line("7 0 1 0 0 1 2 3 1 a.png\n");
  const std::vector<PoseEntry> turned = ReadPoseList(line, "poses.txt");
  ASSERT_EQ(turned.size(), 1u);
  EXPECT_DOUBLE_EQ(turned[0].cam_from_world.rotation.x(), 1);
}

TEST(PoseListTest, MalformedLinesNameFileLineAndWhat) {
  auto error_of = [](const std::string& text) {
    std::istringstream in(text);
    return testing::InputErrorOf([&] { ReadPoseList(in, "poses.txt"); });
  };
  EXPECT_THAT(error_of("# poses\n1 1 0 0 0 0 0 0 1\n"), ::testing::HasSubstr("poses.txt:2:"));
  EXPECT_THAT(error_of("1 1 0 0 0 x 0 0 1 a.png\n"), ::testing::HasSubstr("poses.txt:1:"));
  EXPECT_THAT(error_of("1 0 0 0 0 0 0 0 1 a.png\n"), ::testing::HasSubstr("zero norm"));
  EXPECT_THROW(ReadPoseList("/nonexistent/poses.txt"), InputError);
}

TEST(PoseListTest, OnlyCommentsIsNoDataAndAMissingFileIsNotEmpty) {
  testing::ScratchDir dir;
  testing::WriteText(dir / "empty.txt", "# ID QW QX QY QZ TX TY TZ CAMERA_ID NAME\n\n");
  EXPECT_TRUE(HasNoDataLines(dir / "empty.txt"));
  EXPECT_FALSE(HasNoDataLines(dir / "missing.txt"));
}

}  // namespace
}  // namespace sextant
