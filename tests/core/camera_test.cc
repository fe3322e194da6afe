#include "sextant/core/camera.h"

#include <gtest/gtest.h>

#include "sextant/core/error.h"
#include "sextant/core/pixel_convention.h"

namespace sextant {
namespace {

TEST(CameraTest, ColmapPrincipalPointIsShiftedByHalfAPixel) {
  const Camera c =
      Camera::FromColmap(CameraModel::kPinhole, 768, 512, {689.87, 691.04, 380.2975, 251.8275});
  EXPECT_DOUBLE_EQ(c.cx, 379.7975);
  EXPECT_DOUBLE_EQ(c.cy, 251.3275);
  const std::vector<double> back = c.ToColmapParams();
  ASSERT_EQ(back.size(), 4u);
  EXPECT_DOUBLE_EQ(back[2], 380.2975);
}

TEST(CameraTest, PointOnTheOpticalAxisLandsOnThePrincipalPoint) {
  const Camera c = Camera::FromColmap(CameraModel::kSimpleRadial, 640, 480, {500, 320, 240, 0.1});
  const Eigen::Vector2d px = c.ImageFromCam({0, 0, 3});
  EXPECT_DOUBLE_EQ(px.x(), 319.5);
  EXPECT_DOUBLE_EQ(px.y(), 239.5);
}

TEST(CameraTest, EveryModelReadsItsParameters) {
  const Camera simple = Camera::FromColmap(CameraModel::kSimplePinhole, 10, 10, {5, 5, 5});
  EXPECT_EQ(simple.fx, 5);
  EXPECT_EQ(simple.fy, 5);
  const Camera radial = Camera::FromColmap(CameraModel::kRadial, 10, 10, {5, 5, 5, 0.1, 0.2});
  EXPECT_EQ(radial.k1, 0.1);
  EXPECT_EQ(radial.k2, 0.2);
  const Camera opencv =
      Camera::FromColmap(CameraModel::kOpenCV, 10, 10, {5, 6, 5, 5, 0.1, 0.2, 0.01, 0.02});
  EXPECT_EQ(opencv.fy, 6);
  EXPECT_EQ(opencv.p1, 0.01);
  EXPECT_EQ(opencv.p2, 0.02);
  EXPECT_EQ(opencv.ToColmapParams().size(), 8u);
}

TEST(CameraTest, UndistortInvertsDistort) {
  const Camera c = Camera::FromColmap(CameraModel::kOpenCV, 640, 480,
                                      {500, 510, 320, 240, -0.28, 0.09, 0.001, -0.0005});
  for (double x = -0.6; x <= 0.6; x += 0.2) {
    for (double y = -0.45; y <= 0.45; y += 0.15) {
      const Eigen::Vector2d n(x, y);
      const Eigen::Vector2d back = c.Undistort(c.Distort(n));
      EXPECT_NEAR((back - n).norm(), 0, 1e-10) << x << " " << y;
      const Eigen::Vector2d pixel = c.ImageFromCam({x, y, 1});
      EXPECT_NEAR((c.NormalizedFromImage(pixel) - n).norm(), 0, 1e-10);
    }
  }
}

TEST(CameraTest, RadialDistortionMovesPointsOutwardForPositiveK) {
  const Camera c = Camera::FromColmap(CameraModel::kRadial, 640, 480, {500, 320, 240, 0.1, 0});
  const Eigen::Vector2d d = c.Distort({0.5, 0});
  EXPECT_DOUBLE_EQ(d.x(), 0.5 * (1 + 0.1 * 0.25));
}

TEST(CameraTest, BadParametersAreRefused) {
  EXPECT_THROW(Camera::FromColmap(CameraModel::kPinhole, 10, 10, {1, 2, 3}), InputError);
  EXPECT_THROW(Camera::FromColmap(CameraModel::kPinhole, 10, 10, {1, NAN, 3, 4}), InputError);
  EXPECT_THROW(Camera::FromColmap(CameraModel::kPinhole, 10, 10, {-1, 1, 3, 4}), InputError);
  EXPECT_THROW(Camera::FromColmap(CameraModel::kPinhole, 0, 10, {1, 1, 3, 4}), InputError);
}

TEST(CameraTest, ModelNamesRoundTrip) {
  for (CameraModel m :
       {CameraModel::kSimplePinhole, CameraModel::kPinhole, CameraModel::kSimpleRadial,
        CameraModel::kRadial, CameraModel::kOpenCV, CameraModel::kOpenCVFisheye,
        CameraModel::kFullOpenCV, CameraModel::kSimpleRadialFisheye, CameraModel::kRadialFisheye,
        CameraModel::kThinPrismFisheye}) {
    EXPECT_EQ(CameraModelFromName(CameraModelName(m)), m);
    EXPECT_EQ(CameraModelFromColmapId(CameraModelColmapId(m)), m);
    // Every parameter list reads back.
    std::vector<double> params(static_cast<std::size_t>(CameraModelNumParams(m)), 0.125);
    params[0] = params[1] = 300;
    if (params.size() > 3) params[2] = params[3] = 300;
    const Camera c = Camera::FromColmap(m, 640, 480, params);
    EXPECT_EQ(c.ToColmapParams(), params) << CameraModelName(m);
  }
  EXPECT_EQ(CameraModelColmapId(CameraModel::kOpenCVFisheye), 5);
  EXPECT_EQ(CameraModelColmapId(CameraModel::kFullOpenCV), 6);
  EXPECT_EQ(CameraModelColmapId(CameraModel::kThinPrismFisheye), 10);
  EXPECT_FALSE(CameraModelFromName("FOV").has_value());  // COLMAP's id 7: not read
  EXPECT_FALSE(CameraModelFromColmapId(7).has_value());
  EXPECT_FALSE(CameraModelFromColmapId(42).has_value());
  EXPECT_NE(UnsupportedCameraModelText("FOV").find("OPENCV_FISHEYE"), std::string::npos);
}

TEST(CameraTest, ModelsParametersAreMappedToOpenCvsNames) {
  const Camera full = Camera::FromColmap(CameraModel::kFullOpenCV, 10, 10,
                                         {5, 6, 5, 5, 0.1, 0.2, 0.01, 0.02, 0.3, 0.4, 0.5, 0.6});
  EXPECT_EQ(full.p2, 0.02);
  EXPECT_EQ(full.k3, 0.3);
  EXPECT_EQ(full.k6, 0.6);
  const Camera fisheye =
      Camera::FromColmap(CameraModel::kOpenCVFisheye, 10, 10, {5, 6, 5, 5, 0.1, 0.2, 0.3, 0.4});
  EXPECT_TRUE(fisheye.IsFisheye());
  EXPECT_EQ(fisheye.k3, 0.3);
  EXPECT_EQ(fisheye.k4, 0.4);
  const Camera prism = Camera::FromColmap(CameraModel::kThinPrismFisheye, 10, 10,
                                          {5, 6, 5, 5, 0.1, 0.2, 0.01, 0.02, 0.3, 0.4, 7, 8});
  EXPECT_EQ(prism.p1, 0.01);
  EXPECT_EQ(prism.k4, 0.4);
  EXPECT_EQ(prism.sx1, 7);
  EXPECT_EQ(prism.sy1, 8);
}

TEST(CameraTest, ACoefficientTheModelDoesNotHaveIsRefused) {
  Camera c = Camera::FromColmap(CameraModel::kOpenCV, 640, 480, {5, 6, 5, 5, 0.1, 0.2, 0, 0});
  c.k3 = 0.1;
  EXPECT_NE(c.Validate().find("OPENCV has no k3"), std::string::npos) << c.Validate();
  c = Camera::FromColmap(CameraModel::kSimpleRadial, 640, 480, {5, 5, 5, 0.1});
  c.fy = 6;
  EXPECT_NE(c.Validate().find("one focal length"), std::string::npos) << c.Validate();
}

TEST(PixelConventionTest, ImageBoundsFollowPixelCentres) {
  EXPECT_TRUE(InsideImage(-0.5, -0.5, 4, 3));
  EXPECT_TRUE(InsideImage(3.49, 2.49, 4, 3));
  EXPECT_FALSE(InsideImage(3.5, 0, 4, 3));
  EXPECT_FALSE(InsideImage(0, -0.51, 4, 3));
}

}  // namespace
}  // namespace sextant
