// COLMAP readers and writers on the shared Strecha scenes (SEXTANT_DATA).
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "model_compare.h"
#include "sextant/sfm/colmap.h"
#include "sextant/testing/data.h"

namespace sextant {
namespace {

namespace fs = std::filesystem;
using testing::DataDir;
using testing::ScratchDir;

class SceneTest : public ::testing::TestWithParam<std::string> {
 protected:
  fs::path Colmap() const { return DataDir() / GetParam() / "colmap"; }
};

TEST_P(SceneTest, TextAndBinaryHoldTheSameModel) {
  const Reconstruction text = ReadColmapText(Colmap() / "sparse_txt");
  const Reconstruction binary = ReadColmapBinary(Colmap() / "sparse_bin");
  EXPECT_EQ(text.cameras.size(), 1u);
  EXPECT_GT(text.images.size(), 10u);
  EXPECT_GT(text.points.size(), 1000u);
  ExpectSameModel(text, binary, 1e-12);
}

TEST_P(SceneTest, ReadColmapOnTheParentPrefersBinary) {
  const Reconstruction rec = ReadColmap(Colmap());
  EXPECT_EQ(rec.source, "colmap-binary " + (Colmap() / "sparse_bin").string());
  const Reconstruction text = ReadColmap(Colmap() / "sparse_txt");
  EXPECT_EQ(text.source, "colmap-text " + (Colmap() / "sparse_txt").string());
}

TEST_P(SceneTest, ProjectingPointsReproducesTheirObservations) {
  const Reconstruction rec = ReadColmap(Colmap());
  double sum = 0;
  std::size_t count = 0, behind = 0;
  ForEachObservation(rec, [&](const Observation& o) {
    behind += o.in_cam.z() <= 0;
    sum += (o.projected - o.point2d.xy).norm();
    ++count;
  });
  EXPECT_EQ(behind, 0u) << "observations of points behind their camera";
  ASSERT_GT(count, 1000u);
  const double mean = sum / static_cast<double>(count);
  EXPECT_LT(mean, 1.0);
  if (GetParam() == "strecha_fountain_P11_quarter") {
    EXPECT_NEAR(mean, 0.274, 0.02);
  }
}

TEST_P(SceneTest, WriteThenReadGivesTheSameModel) {
  const Reconstruction original = ReadColmap(Colmap());
  const ScratchDir scratch;
  WriteColmapText(original, scratch / "text");
  WriteColmapBinary(original, scratch / "nested" / "binary");
  const Reconstruction text = ReadColmap(scratch / "text");
  const Reconstruction binary = ReadColmap(scratch / "nested" / "binary");
  EXPECT_EQ(text.source.rfind("colmap-text ", 0), 0u);
  EXPECT_EQ(binary.source.rfind("colmap-binary ", 0), 0u);
  ExpectSameModel(original, text, 1e-12);
  ExpectSameModel(original, binary, 0);
}

INSTANTIATE_TEST_SUITE_P(Strecha, SceneTest,
                         ::testing::Values("strecha_fountain_P11_quarter", "strecha_fountain_P11",
                                           "strecha_herzjesu_P25"),
                         [](const ::testing::TestParamInfo<std::string>& test_param) {
                           return test_param.param;
                         });

TEST(ColmapQuarterFountain, CameraIsInTheOpenCvConvention) {
  const Reconstruction rec = ReadColmap(DataDir() / "strecha_fountain_P11_quarter" / "colmap");
  ASSERT_EQ(rec.cameras.size(), 1u);
  const Camera& camera = rec.cameras.at(1);
  EXPECT_EQ(camera.model, CameraModel::kPinhole);
  EXPECT_EQ(camera.width, 768);
  EXPECT_EQ(camera.height, 512);
  EXPECT_NEAR(camera.fx, 689.87, 1e-9);
  EXPECT_NEAR(camera.fy, 691.04, 1e-9);
  EXPECT_NEAR(camera.cx, 379.7975, 1e-9);
  EXPECT_NEAR(camera.cy, 251.3275, 1e-9);
  EXPECT_EQ(rec.images.size(), 11u);
  EXPECT_EQ(rec.points.size(), 4589u);
  const Image* image = rec.FindImageByName("0000.jpg");
  ASSERT_NE(image, nullptr);
  EXPECT_EQ(image->id, 1u);
  EXPECT_EQ(rec.FindImageByName("missing.jpg"), nullptr);
  // First pose of cameras_w2c.txt, unchanged by the triangulation.
  EXPECT_NEAR(image->cam_from_world.rotation.w(), 0.571883188207, 1e-11);
  EXPECT_NEAR(image->cam_from_world.rotation.x(), -0.631199728688, 1e-11);
  EXPECT_NEAR(image->cam_from_world.translation.z(), -9.844838837, 1e-9);
  // First keypoint of images.txt, corner origin moved to the pixel centre.
  ASSERT_FALSE(image->points2d.empty());
  EXPECT_NEAR(image->points2d[0].xy.x(), 349.86587524414062 - 0.5, 1e-9);
  EXPECT_NEAR(image->points2d[0].xy.y(), 0.92868912220001221 - 0.5, 1e-9);
  EXPECT_EQ(image->points2d[0].point3d_id, -1);
}

TEST(ColmapQuarterFountain, TrainSplitHasNoQueryImage) {
  const Reconstruction rec =
      ReadColmap(DataDir() / "strecha_fountain_P11_quarter" / "colmap" / "train_split");
  EXPECT_EQ(rec.FindImageByName("0002.jpg"), nullptr);
  EXPECT_NE(rec.FindImageByName("0001.jpg"), nullptr);
}

}  // namespace
}  // namespace sextant
