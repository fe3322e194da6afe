// Cameras read from cameras.txt project like OpenCV's projectPoints with the same K and
// distortion (the principal point moved by half a pixel from COLMAP's corner origin).
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>

#include <sstream>
#include <string>
#include <vector>

#include "sextant/sfm/colmap.h"

namespace sextant {
namespace {

struct ModelCase {
  std::string line;          // cameras.txt
  std::vector<double> k;     // OpenCV's fx fy cx cy in its (centre) convention
  std::vector<double> dist;  // k1 k2 p1 p2
};

class CameraProjection : public ::testing::TestWithParam<ModelCase> {};

TEST_P(CameraProjection, MatchesOpenCv) {
  const ModelCase& c = GetParam();
  Reconstruction rec;
  std::istringstream in(c.line);
  ReadColmapCamerasText(in, "cameras.txt", &rec);
  const Camera& camera = rec.cameras.at(1);

  const cv::Matx33d K(c.k[0], 0, c.k[2], 0, c.k[1], c.k[3], 0, 0, 1);
  const std::vector<cv::Point3d> points = {
      {0.0, 0.0, 2.0}, {0.3, -0.2, 1.5}, {-0.5, 0.4, 2.5}, {0.8, 0.6, 3.0}, {-0.1, -0.7, 1.2}};
  std::vector<cv::Point2d> expected;
  cv::projectPoints(points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, c.dist, expected);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector2d pixel =
        camera.ImageFromCam(Eigen::Vector3d(points[i].x, points[i].y, points[i].z));
    EXPECT_NEAR(pixel.x(), expected[i].x, 1e-9) << c.line << " point " << i;
    EXPECT_NEAR(pixel.y(), expected[i].y, 1e-9) << c.line << " point " << i;
  }
}

// The COLMAP model's name, the second field of the cameras.txt line, names the test.
std::string ModelName(const ::testing::TestParamInfo<ModelCase>& test_param) {
  std::istringstream line(test_param.param.line);
  std::string id, model;
  line >> id >> model;
  return model;
}

INSTANTIATE_TEST_SUITE_P(
    Models, CameraProjection,
    ::testing::Values(
        ModelCase{"1 SIMPLE_PINHOLE 640 480 500 320.5 240.5", {500, 500, 320, 240}, {0, 0, 0, 0}},
        ModelCase{"1 PINHOLE 640 480 500 510 321 239", {500, 510, 320.5, 238.5}, {0, 0, 0, 0}},
        ModelCase{"1 SIMPLE_RADIAL 640 480 500 320.5 240.5 -0.08",
                  {500, 500, 320, 240},
                  {-0.08, 0, 0, 0}},
        ModelCase{"1 RADIAL 640 480 500 320.5 240.5 -0.08 0.02",
                  {500, 500, 320, 240},
                  {-0.08, 0.02, 0, 0}},
        ModelCase{"1 OPENCV 640 480 500 510 321 239 -0.08 0.02 0.001 -0.002",
                  {500, 510, 320.5, 238.5},
                  {-0.08, 0.02, 0.001, -0.002}}),
    ModelName);

}  // namespace
}  // namespace sextant
