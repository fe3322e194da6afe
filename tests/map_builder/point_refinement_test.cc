// Re-triangulation of a 3D keypoint from the extractor's own detections of it.
#include "point_refinement.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace sextant {
namespace {

// Cameras on a line along x, `baseline` apart, all looking down +z at points about 5 m away.
std::vector<TrainingImage> Row(int count, double baseline) {
  std::vector<TrainingImage> images;
  for (int j = 0; j < count; ++j) {
    TrainingImage image;
    image.name = "view" + std::to_string(j);
    image.camera = Camera::FromColmap(CameraModel::kPinhole, 640, 480, {500, 500, 320, 240});
    image.cam_from_world.translation = Eigen::Vector3d(-baseline * j, 0, 0);
    images.push_back(image);
  }
  return images;
}

// What each image sees of `point`, moved by `offset_px` in x in the image `moved`.
std::vector<KeypointObservation> Detections(const Eigen::Vector3d& point,
                                            const std::vector<TrainingImage>& images,
                                            int moved = -1, float offset_px = 0) {
  std::vector<KeypointObservation> observations;
  for (std::size_t j = 0; j < images.size(); ++j) {
    const Eigen::Vector2d uv = images[j].camera.ImageFromCam(images[j].cam_from_world * point);
    KeypointObservation o;
    o.image_index = static_cast<std::uint32_t>(j);
    o.x = static_cast<float>(uv.x()) + (static_cast<int>(j) == moved ? offset_px : 0.0f);
    o.y = static_cast<float>(uv.y());
    observations.push_back(o);
  }
  return observations;
}

TEST(PointRefinementTest, MovesTheModelsPointOntoTheDetections) {
  const std::vector<TrainingImage> images = Row(4, 0.5);
  const Eigen::Vector3d detected(0.3, -0.2, 5.0);
  const Eigen::Vector3d model = detected + Eigen::Vector3d(0.004, -0.003, 0.02);
  const Eigen::Vector3d refined =
      RefineToObservations(model, Detections(detected, images), images, {});
  EXPECT_LT((refined - detected).norm(), 1e-5) << refined.transpose();
}

TEST(PointRefinementTest, ANarrowBaselineKeepsThePoint) {
  // 2 cm apart at 5 m: 0.23 degrees between the rays, under the 1.5 degree floor.
  const std::vector<TrainingImage> images = Row(2, 0.02);
  const Eigen::Vector3d detected(0.3, -0.2, 5.0), model(0.302, -0.2, 5.05);
  EXPECT_EQ(RefineToObservations(model, Detections(detected, images), images, {}), model);
}

TEST(PointRefinementTest, ADetectionThatCannotBeFitKeepsThePoint) {
  const std::vector<TrainingImage> images = Row(4, 0.5);
  const Eigen::Vector3d detected(0.3, -0.2, 5.0);
  const Eigen::Vector3d model = detected + Eigen::Vector3d(0.002, 0, 0);
  // One detection 6 px off the others' point: the best fit leaves an error above 1.5 px.
  const std::vector<KeypointObservation> outlier = Detections(detected, images, 1, 6.0f);
  EXPECT_EQ(RefineToObservations(model, outlier, images, {.max_error_px = 1.5}), model);
  // With a looser bound the same detections move it.
  EXPECT_NE(RefineToObservations(model, outlier, images, {.max_error_px = 10}), model);
}

TEST(PointRefinementTest, OneViewOrAPointBehindACameraKeepsThePoint) {
  const std::vector<TrainingImage> images = Row(3, 0.5);
  const Eigen::Vector3d detected(0.3, -0.2, 5.0), model(0.31, -0.2, 5.0);
  std::vector<KeypointObservation> one = Detections(detected, images);
  one.resize(1);
  EXPECT_EQ(RefineToObservations(model, one, images, {}), model);
  const Eigen::Vector3d behind(0.3, -0.2, -5.0);
  EXPECT_EQ(RefineToObservations(behind, Detections(detected, images), images, {}), behind);
}

}  // namespace
}  // namespace sextant
