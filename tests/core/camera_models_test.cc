// Every camera model against OpenCV's own functions (cv::projectPoints, cv::undistortPoints,
// cv::fisheye::projectPoints, cv::fisheye::undistortPoints), over the whole image, to 1e-6 px.
// Beyond 90 degrees from the axis OpenCV has no reference (its fisheye model divides by z), so
// the edge of a 190-degree lens is checked against the Kannala-Brandt formula written out here.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>

#include <cmath>
#include <numbers>
#include <vector>

#include "sextant/core/camera.h"

namespace sextant {
namespace {

constexpr double kTolerancePx = 1e-6;

Camera Make(CameraModel model, int width, int height, const std::vector<double>& params) {
  return Camera::FromParams(model, width, height, params);
}

// A 640x480 webcam's OpenCV calibration (five terms), TUM RGB-D's Kinect (k3 = 1.16), a
// rational wide lens, and a 190-degree fisheye on an 848x800 sensor.
Camera Webcam() {
  return Make(CameraModel::kOpenCV, 640, 480, {500, 505, 319.5, 239.5, -0.28, 0.09, 1e-3, -5e-4});
}
Camera Kinect() {
  return Make(CameraModel::kFullOpenCV, 640, 480,
              {517.3, 516.5, 318.6, 255.3, 0.2624, -0.9531, -0.0054, 0.0026, 1.1633, 0, 0, 0});
}
Camera RationalWide() {
  return Make(CameraModel::kFullOpenCV, 1280, 720,
              {600, 600, 639.5, 359.5, 0.1, 0.002, 2e-4, -3e-4, 0, 0.5, 0.01, 0});
}
Camera Fisheye190() {
  return Make(CameraModel::kOpenCVFisheye, 848, 800,
              {270.2, 270.4, 423.5, 399.5, -0.0079, 0.0431, -0.041, 0.008});
}

// Pixels over the whole image: a grid, its last row and column, and the corners.
std::vector<Eigen::Vector2d> ImagePixels(const Camera& c, int step) {
  std::vector<Eigen::Vector2d> pixels;
  for (int v = 0; v <= c.height; v += step) {
    for (int u = 0; u <= c.width; u += step) {
      pixels.emplace_back(std::min(u, c.width - 1) - 0.49, std::min(v, c.height - 1) - 0.49);
    }
  }
  pixels.emplace_back(c.width - 0.51, c.height - 0.51);
  return pixels;
}

cv::Mat CameraMatrix(const Camera& c) {
  return (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
}

cv::Mat PerspectiveCoefficients(const Camera& c) {
  return (cv::Mat_<double>(1, 8) << c.k1, c.k2, c.p1, c.p2, c.k3, c.k4, c.k5, c.k6);
}

cv::Mat FisheyeCoefficients(const Camera& c) {
  return (cv::Mat_<double>(1, 4) << c.k1, c.k2, c.k3, c.k4);
}

// The angle between two rays, exact near zero (acos of the dot product is not).
double AngleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

std::vector<cv::Point3d> ToCv(const std::vector<Eigen::Vector3d>& points) {
  std::vector<cv::Point3d> out;
  for (const Eigen::Vector3d& p : points) out.emplace_back(p.x(), p.y(), p.z());
  return out;
}

// The rays through every pixel of the image, by Sextant's unprojection (within the domain).
std::vector<Eigen::Vector3d> RaysOfImage(const Camera& c, const std::vector<Eigen::Vector2d>& px) {
  const CameraDomain domain = c.Domain();
  std::vector<Eigen::Vector3d> rays;
  for (const Eigen::Vector2d& pixel : px) {
    Eigen::Vector3d ray;
    EXPECT_TRUE(c.Unproject(pixel, domain, &ray))
        << CameraModelName(c.model) << ": " << pixel.transpose() << " is outside the domain "
        << domain.max_radius << " " << domain.max_distorted_radius;
    rays.push_back(ray);
  }
  return rays;
}

void ExpectPerspectiveMatchesOpenCv(const Camera& c) {
  SCOPED_TRACE(std::string(CameraModelName(c.model)));
  const std::vector<Eigen::Vector2d> pixels = ImagePixels(c, 16);
  const std::vector<Eigen::Vector3d> rays = RaysOfImage(c, pixels);
  // Sextant's ray through each pixel, projected by OpenCV, lands on that pixel.
  std::vector<cv::Point2d> projected;
  cv::projectPoints(ToCv(rays), cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), CameraMatrix(c),
                    PerspectiveCoefficients(c), projected);
  double worst = 0;
  for (std::size_t i = 0; i < pixels.size(); ++i) {
    worst =
        std::max(worst, std::hypot(projected[i].x - pixels[i].x(), projected[i].y - pixels[i].y()));
    // And Sextant's own projection agrees with OpenCV's.
    const Eigen::Vector2d mine = c.ImageFromCam(rays[i]);
    worst = std::max(worst, std::hypot(projected[i].x - mine.x(), projected[i].y - mine.y()));
  }
  EXPECT_LT(worst, kTolerancePx);
  // OpenCV's undistortion of each pixel gives Sextant's ray (in pixels of the focal length).
  std::vector<cv::Point2d> cv_pixels, normalized;
  for (const Eigen::Vector2d& p : pixels) cv_pixels.emplace_back(p.x(), p.y());
  cv::undistortPoints(cv_pixels, normalized, CameraMatrix(c), PerspectiveCoefficients(c),
                      cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT, 2000, 0));
  worst = 0;
  for (std::size_t i = 0; i < pixels.size(); ++i) {
    const Eigen::Vector2d mine = rays[i].hnormalized();
    worst = std::max(worst, std::hypot(c.fx * (normalized[i].x - mine.x()),
                                       c.fy * (normalized[i].y - mine.y())));
  }
  EXPECT_LT(worst, kTolerancePx);
}

TEST(CameraModelsTest, PerspectiveModelsMatchOpenCvOverTheWholeImage) {
  ExpectPerspectiveMatchesOpenCv(Webcam());
  ExpectPerspectiveMatchesOpenCv(Kinect());
  ExpectPerspectiveMatchesOpenCv(RationalWide());
  ExpectPerspectiveMatchesOpenCv(Make(CameraModel::kPinhole, 640, 480, {500, 505, 319.5, 239.5}));
  ExpectPerspectiveMatchesOpenCv(
      Make(CameraModel::kRadial, 640, 480, {500, 319.5, 239.5, -0.2, 0.05}));
}

void ExpectFisheyeMatchesOpenCv(const Camera& c) {
  SCOPED_TRACE(std::string(CameraModelName(c.model)));
  const std::vector<Eigen::Vector2d> pixels = ImagePixels(c, 16);
  const std::vector<Eigen::Vector3d> all_rays = RaysOfImage(c, pixels);
  // OpenCV's fisheye projects points in front of the camera only (z > 0, below 90 degrees).
  std::vector<Eigen::Vector2d> front_pixels;
  std::vector<Eigen::Vector3d> rays;
  for (std::size_t i = 0; i < pixels.size(); ++i) {
    if (all_rays[i].z() > 1e-3) {
      front_pixels.push_back(pixels[i]);
      rays.push_back(all_rays[i]);
    }
  }
  ASSERT_GT(rays.size(), pixels.size() / 2);
  std::vector<cv::Point2d> projected;
  cv::fisheye::projectPoints(ToCv(rays), projected, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0),
                             CameraMatrix(c), FisheyeCoefficients(c));
  double worst = 0;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const Eigen::Vector2d mine = c.ImageFromCam(rays[i]);
    worst = std::max(worst, std::hypot(projected[i].x - front_pixels[i].x(),
                                       projected[i].y - front_pixels[i].y()));
    worst = std::max(worst, std::hypot(projected[i].x - mine.x(), projected[i].y - mine.y()));
  }
  EXPECT_LT(worst, kTolerancePx);
  std::vector<cv::Point2d> cv_pixels, normalized;
  for (const Eigen::Vector2d& p : front_pixels) cv_pixels.emplace_back(p.x(), p.y());
  cv::fisheye::undistortPoints(cv_pixels, normalized, CameraMatrix(c), FisheyeCoefficients(c),
                               cv::noArray(), cv::noArray(),
                               cv::TermCriteria(cv::TermCriteria::COUNT, 200, 0));
  // Compared as angles (pixels of the focal length): x/z magnifies errors near 90 degrees.
  worst = 0;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const Eigen::Vector3d theirs =
        Eigen::Vector3d(normalized[i].x, normalized[i].y, 1).normalized();
    worst = std::max(worst, c.fx * AngleBetween(theirs, rays[i]));
  }
  EXPECT_LT(worst, kTolerancePx);
}

TEST(CameraModelsTest, FisheyeModelsMatchOpenCvInFrontOfTheCamera) {
  ExpectFisheyeMatchesOpenCv(Fisheye190());
  ExpectFisheyeMatchesOpenCv(
      Make(CameraModel::kSimpleRadialFisheye, 848, 800, {286, 423.5, 399.5, -0.02}));
  ExpectFisheyeMatchesOpenCv(
      Make(CameraModel::kRadialFisheye, 848, 800, {286, 423.5, 399.5, -0.02, 0.003}));
}

TEST(CameraModelsTest, The190DegreeLensIsExactToItsEdgeBehindTheCamera) {
  const Camera c = Fisheye190();
  const CameraDomain domain = c.Domain();
  double worst = 0;
  int beyond_90 = 0;
  for (double degrees = 0.5; degrees <= 95.0; degrees += 0.5) {
    const double theta = degrees * std::numbers::pi / 180;
    for (double phi = 0; phi < 2 * std::numbers::pi; phi += 0.3) {
      const Eigen::Vector3d ray(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                                std::cos(theta));
      // Kannala-Brandt, as OpenCV documents it for cv::fisheye.
      const double t2 = theta * theta;
      const double theta_d = theta * (1 + t2 * (c.k1 + t2 * (c.k2 + t2 * (c.k3 + t2 * c.k4))));
      const Eigen::Vector2d expected(c.fx * theta_d * std::cos(phi) + c.cx,
                                     c.fy * theta_d * std::sin(phi) + c.cy);
      Eigen::Vector2d pixel;
      ASSERT_TRUE(c.Project(3.0 * ray, domain, &pixel)) << degrees;
      worst = std::max(worst, (pixel - expected).norm());
      Eigen::Vector3d back;
      ASSERT_TRUE(c.Unproject(pixel, domain, &back)) << degrees;
      worst = std::max(worst, (c.ImageFromCam(back) - pixel).norm());
      worst = std::max(worst, c.fx * AngleBetween(back, ray));
      if (ray.z() < 0) ++beyond_90;
    }
  }
  EXPECT_LT(worst, kTolerancePx);
  EXPECT_GT(beyond_90, 100);
  // The 95-degree ray lands on the sensor: the image holds the whole 190-degree field.
  const Eigen::Vector2d edge = c.ImageFromCam(
      {std::sin(95 * std::numbers::pi / 180), 0, std::cos(95 * std::numbers::pi / 180)});
  EXPECT_GT(edge.x(), 0);
  EXPECT_LT(edge.x(), c.width);
}

TEST(CameraModelsTest, ThinPrismFisheyeIsOpenCvsDistortionOnEquidistantCoordinates) {
  // THIN_PRISM_FISHEYE distorts the equidistant coordinates with OpenCV's radial, tangential and
  // thin-prism terms (k4 = 0 here: OpenCV's rational radial has no r^8 term).
  const Camera c = Make(CameraModel::kThinPrismFisheye, 848, 800,
                        {286, 287, 423.5, 399.5, -0.01, 0.04, 2e-4, -3e-4, -0.005, 0, 1e-3, -8e-4});
  std::vector<Eigen::Vector3d> equidistant;
  std::vector<Eigen::Vector2d> mine;
  for (double degrees = 1; degrees < 95; degrees += 2) {
    const double theta = degrees * std::numbers::pi / 180;
    for (double phi = 0.1; phi < 2 * std::numbers::pi; phi += 0.4) {
      const Eigen::Vector3d ray(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                                std::cos(theta));
      equidistant.push_back(c.PlaneFromCam(ray).homogeneous());
      mine.push_back(c.ImageFromCam(ray));
    }
  }
  const cv::Mat coefficients =
      (cv::Mat_<double>(1, 12) << c.k1, c.k2, c.p1, c.p2, c.k3, 0, 0, 0, c.sx1, 0, c.sy1, 0);
  std::vector<cv::Point2d> projected;
  cv::projectPoints(ToCv(equidistant), cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), CameraMatrix(c),
                    coefficients, projected);
  double worst = 0;
  for (std::size_t i = 0; i < mine.size(); ++i) {
    worst = std::max(worst, std::hypot(projected[i].x - mine[i].x(), projected[i].y - mine[i].y()));
  }
  EXPECT_LT(worst, kTolerancePx);
  // And it inverts over the whole image.
  const std::vector<Eigen::Vector2d> pixels = ImagePixels(c, 16);
  const std::vector<Eigen::Vector3d> rays = RaysOfImage(c, pixels);
  worst = 0;
  for (std::size_t i = 0; i < pixels.size(); ++i) {
    worst = std::max(worst, (c.ImageFromCam(rays[i]) - pixels[i]).norm());
  }
  EXPECT_LT(worst, kTolerancePx);
}

TEST(CameraModelsTest, JacobiansMatchFiniteDifferences) {
  for (const Camera& c :
       {Webcam(), Kinect(), RationalWide(), Fisheye190(),
        Make(CameraModel::kThinPrismFisheye, 848, 800,
             {286, 287, 423.5, 399.5, -0.01, 0.04, 2e-4, -3e-4, -0.005, 0.002, 1e-3, -8e-4})}) {
    SCOPED_TRACE(std::string(CameraModelName(c.model)));
    const CameraDomain domain = c.Domain();
    for (const Eigen::Vector2d& pixel : ImagePixels(c, 97)) {
      Eigen::Vector3d ray;
      ASSERT_TRUE(c.Unproject(pixel, domain, &ray));
      const Eigen::Vector3d p = 2.5 * ray;
      const Eigen::Matrix<double, 2, 3> analytic = c.ImageFromCamJacobian(p);
      Eigen::Matrix<double, 2, 3> numeric;
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector3d h = 1e-6 * Eigen::Vector3d::Unit(k);
        numeric.col(k) = (c.ImageFromCam(p + h) - c.ImageFromCam(p - h)) / 2e-6;
      }
      EXPECT_LT((analytic - numeric).norm(), 1e-5 * (1 + numeric.norm())) << pixel.transpose();
      // Along the ray the projection does not change: the pixel error of a point p seen on the
      // unit ray b is J(b) p / (b . p) to first order.
      EXPECT_LT((c.ImageFromCamJacobian(ray) * ray).norm(), 1e-9);
    }
  }
}

TEST(CameraModelsTest, TheDomainStopsWhereTheLensFoldsBack) {
  // r (1 - 0.5 r^2 + 0.1 r^4) turns at r = 1 and rises again beyond sqrt(2): a point at
  // r = 1.45 would land back inside, on the pixel of a point at r = 0.75.
  const Camera folded = Make(CameraModel::kRadial, 640, 480, {300, 319.5, 239.5, -0.5, 0.1});
  const CameraDomain domain = folded.Domain();
  EXPECT_NEAR(domain.max_radius, 1.0, 1e-9);
  EXPECT_NEAR(domain.max_distorted_radius, 0.6, 1e-9);
  Eigen::Vector2d pixel;
  EXPECT_TRUE(folded.Project({0.9, 0, 1}, domain, &pixel));
  EXPECT_FALSE(folded.Project({1.45, 0, 1}, domain, &pixel));
  EXPECT_FALSE(folded.Project({0.1, 0, -1}, domain, &pixel));  // behind
  Eigen::Vector3d ray;
  EXPECT_TRUE(folded.Unproject({319.5 + 300 * 0.59, 239.5}, domain, &ray));
  EXPECT_NEAR(folded.ImageFromCam(ray).x(), 319.5 + 300 * 0.59, 1e-9);
  EXPECT_FALSE(folded.Unproject({319.5 + 300 * 0.61, 239.5}, domain, &ray));
  // A model that never folds covers 90 degrees (perspective) or 180 (fisheye).
  EXPECT_GT(Webcam().Domain().max_radius, 1.0);
  EXPECT_NEAR(Make(CameraModel::kOpenCVFisheye, 800, 800, {250, 250, 400, 400, 0, 0, 0, 0})
                  .Domain()
                  .max_radius,
              std::numbers::pi, 1e-9);
}

}  // namespace
}  // namespace sextant
