// MeasureModel on hand-made models whose reprojection errors are known, and on a shared scene
// whose README gives them.
#include "sextant/sfm/model_statistics.h"

#include <gtest/gtest.h>

#include "sextant/sfm/colmap.h"
#include "sextant/testing/data.h"

namespace sextant {
namespace {

// One camera at the origin looking down +z, f = 100, and points at z = 10 whose 2D points are
// displaced from their exact projections by the given offsets (pixels).
Reconstruction ModelWithOffsets(const std::vector<double>& offsets_px) {
  Reconstruction rec;
  rec.cameras[1] = Camera{CameraModel::kPinhole, 640, 480, 100, 100, 320, 240};
  Image image;
  image.id = 7;
  image.camera_id = 1;
  image.name = "a.png";
  for (std::size_t i = 0; i < offsets_px.size(); ++i) {
    Point3D p;
    p.id = i + 1;
    p.xyz = Eigen::Vector3d(static_cast<double>(i), 0, 10);
    const Eigen::Vector2d exact = rec.cameras[1].ImageFromCam(p.xyz);
    image.points2d.push_back(
        {exact + Eigen::Vector2d(0, offsets_px[i]), static_cast<std::int64_t>(p.id)});
    p.track = {{7, static_cast<std::uint32_t>(i)}, {7, static_cast<std::uint32_t>(i)}};
    rec.points.push_back(p);
  }
  rec.images[7] = image;
  return rec;
}

TEST(ModelStatistics, ReprojectionErrorsAndTrackLengths) {
  const ModelStatistics s = MeasureModel(ModelWithOffsets({0.5, 1.0, 1.5, 2.0, 10.0}));
  EXPECT_EQ(s.points, 5u);
  EXPECT_EQ(s.observations, 10u);  // two track elements per point
  EXPECT_NEAR(s.reprojection_median_px, 1.5, 1e-9);
  EXPECT_NEAR(s.reprojection_mean_px, 3.0, 1e-9);
  EXPECT_NEAR(s.reprojection_p90_px, 10.0, 1e-9);
  EXPECT_NEAR(s.track_length_median, 2.0, 1e-12);
  EXPECT_EQ(s.image_width, 640);
  EXPECT_EQ(s.image_height, 480);
}

TEST(ModelStatistics, BrokenTrackElementsAreLeftOut) {
  Reconstruction rec = ModelWithOffsets({1.0, 1.0});
  rec.points[0].track.push_back({99, 0});  // no such image
  rec.points[1].track.push_back({7, 42});  // no such 2D point
  rec.points.push_back(Point3D{});         // no track at all
  rec.points.back().xyz = Eigen::Vector3d(0, 0, -5);
  rec.points.back().track = {{7, 0}};  // behind the camera
  const ModelStatistics s = MeasureModel(rec);
  EXPECT_EQ(s.points, 3u);
  EXPECT_EQ(s.observations, 4u);
  EXPECT_NEAR(s.reprojection_median_px, 1.0, 1e-9);
}

TEST(ModelStatistics, NoTracksNoFigures) {
  Reconstruction rec = ModelWithOffsets({1.0});
  rec.points[0].track.clear();
  const ModelStatistics s = MeasureModel(rec);
  EXPECT_FALSE(s.HasReprojection());
  EXPECT_EQ(s.reprojection_median_px, 0);
}

// The README of the quarter fountain gives a mean reprojection error of 0.267 px for the full
// model; its training split must be of the same order, and the kitchen video's model (poses
// held fixed from KinectFusion) several times worse.
TEST(ModelStatistics, SharedScenes) {
  const std::filesystem::path data = testing::DataDir();
  ASSERT_FALSE(data.empty()) << "SEXTANT_DATA (the shared scenes) is missing";
  const ModelStatistics fountain = MeasureModel(
      ReadColmap(data / "strecha_fountain_P11_quarter" / "colmap" / "train_split" / "sparse_bin"));
  EXPECT_GT(fountain.reprojection_mean_px, 0.1);
  EXPECT_LT(fountain.reprojection_mean_px, 0.6);
  const ModelStatistics kitchen = MeasureModel(
      ReadColmap(data / "sevenscenes_redkitchen" / "colmap" / "train_split" / "sparse_bin"));
  EXPECT_GT(kitchen.reprojection_median_px, 3 * fountain.reprojection_median_px);
  EXPECT_EQ(kitchen.image_width, 640);
}

}  // namespace
}  // namespace sextant
