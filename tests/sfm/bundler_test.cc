// Bundler v0.3 reader: cameras and observations land in Sextant's camera and pixel conventions.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <Eigen/Geometry>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "model_compare.h"
#include "sextant/core/error.h"
#include "sextant/sfm/bundler.h"
#include "sextant/testing/data.h"
#include "sextant/testing/errors.h"

namespace sextant {
namespace {

namespace fs = std::filesystem;
using ::testing::AllOf;
using ::testing::HasSubstr;
using testing::ScratchDir;

void WriteFile(const fs::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

void WriteImage(const fs::path& path, int width, int height) {
  ASSERT_TRUE(cv::imwrite(path.string(), cv::Mat(height, width, CV_8UC3, cv::Scalar(90, 60, 30))));
}

// The Bundler projection, as its documentation states it: P = R X + t, p = -P / P.z,
// pixel = f r(p) p, centred, y up.
Eigen::Vector2d BundlerPixel(double f, double k1, double k2, const Eigen::Matrix3d& R,
                             const Eigen::Vector3d& t, const Eigen::Vector3d& X) {
  const Eigen::Vector3d P = R * X + t;
  const Eigen::Vector2d p = -P.head<2>() / P.z();
  const double r2 = p.squaredNorm();
  return f * (1 + k1 * r2 + k2 * r2 * r2) * p;
}

std::string CameraText(double f, double k1, double k2, const Eigen::Matrix3d& R,
                       const Eigen::Vector3d& t) {
  std::ostringstream s;
  s.precision(17);
  s << f << " " << k1 << " " << k2 << "\n";
  for (int r = 0; r < 3; ++r) s << R(r, 0) << " " << R(r, 1) << " " << R(r, 2) << "\n";
  s << t.x() << " " << t.y() << " " << t.z() << "\n";
  return s.str();
}

using testing::InputErrorOf;

class BundlerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    WriteImage(scratch_ / "a.png", 64, 48);
    WriteImage(scratch_ / "c.jpg", 50, 30);
    WriteImage(scratch_ / "d.bmp", 40, 20);
    WriteFile(scratch_ / "list.txt", "a.png\nb.jpg 0 500\nc.jpg\nd.bmp\n\n");
    R2_ = Eigen::AngleAxisd(0.5, Eigen::Vector3d(0.2, 1, 0.3).normalized()).toRotationMatrix();
  }

  std::string Bundle() const {
    const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
    const Eigen::Vector2d x0c0 = BundlerPixel(100, 0.1, 0.01, I, Eigen::Vector3d::Zero(), X0_);
    const Eigen::Vector2d x0c2 = BundlerPixel(120, -0.05, 0.002, R2_, t2_, X0_);
    const Eigen::Vector2d x1c2 = BundlerPixel(120, -0.05, 0.002, R2_, t2_, X1_);
    std::ostringstream s;
    s.precision(17);
    s << "# Bundle file v0.3\n4 2\n"
      << CameraText(100, 0.1, 0.01, I, Eigen::Vector3d::Zero())
      << CameraText(0, 0, 0, Eigen::Matrix3d::Zero(), Eigen::Vector3d::Zero())
      << CameraText(120, -0.05, 0.002, R2_, t2_)
      << CameraText(80, 0, 0, I, Eigen::Vector3d(0, 0, -5));
    s << X0_.x() << " " << X0_.y() << " " << X0_.z() << "\n10 20 30\n"
      << "3 0 5 " << x0c0.x() << " " << x0c0.y() << " 1 2 3.0 4.0 2 7 " << x0c2.x() << " "
      << x0c2.y() << "\n";
    s << X1_.x() << " " << X1_.y() << " " << X1_.z() << "\n200 100 0\n"
      << "2 2 9 " << x1c2.x() << " " << x1c2.y() << " 3 0 4 -4\n";
    return s.str();
  }

  Reconstruction Read(const std::string& bundle) {
    WriteFile(scratch_ / "bundle.out", bundle);
    return ReadBundler(scratch_ / "bundle.out", scratch_ / "list.txt", scratch_.path());
  }

  ScratchDir scratch_;
  Eigen::Matrix3d R2_;
  const Eigen::Vector3d t2_{0.2, -0.1, -1.0};
  const Eigen::Vector3d X0_{1.0, 0.5, -10.0};
  const Eigen::Vector3d X1_{0.5, -0.5, -5.0};
};

TEST_F(BundlerTest, HandComputedPixel) {
  const Reconstruction rec = Read(Bundle());
  ASSERT_TRUE(rec.images.contains(1));
  const Camera& camera = rec.cameras.at(1);
  EXPECT_EQ(camera.model, CameraModel::kRadial);
  EXPECT_EQ(camera.width, 64);
  EXPECT_EQ(camera.height, 48);
  EXPECT_EQ(camera.fx, 100);
  EXPECT_EQ(camera.fy, 100);
  EXPECT_EQ(camera.cx, 31.5);  // (w - 1) / 2: Bundler's centre in the pixel-centre convention
  EXPECT_EQ(camera.cy, 23.5);
  EXPECT_EQ(camera.k1, 0.1);
  EXPECT_EQ(camera.k2, 0.01);

  // By hand: p = -P / P.z = (0.1, 0.05), |p|^2 = 0.0125, r = 1 + 0.1 * 0.0125 + 0.01 * 0.0125^2
  // = 1.0012515625, Bundler pixel (10.012515625, 5.0062578125) from the centre with y up, so
  // u = 31.5 + 10.012515625, v = 23.5 - 5.0062578125.
  const Eigen::Vector2d expected(41.512515625, 18.4937421875);
  const Image& image = rec.images.at(1);
  ASSERT_EQ(image.points2d.size(), 1u);
  EXPECT_NEAR((image.points2d[0].xy - expected).norm(), 0, 1e-9);
  EXPECT_EQ(image.points2d[0].point3d_id, 1);
  const Eigen::Vector3d in_cam = image.cam_from_world * X0_;
  EXPECT_GT(in_cam.z(), 0);
  EXPECT_NEAR((camera.ImageFromCam(in_cam) - expected).norm(), 0, 1e-9);
}

TEST_F(BundlerTest, EveryObservationIsTheProjection) {
  const Reconstruction rec = Read(Bundle());
  EXPECT_EQ(rec.source, "bundler " + (scratch_ / "bundle.out").string());
  ASSERT_EQ(rec.points.size(), 2u);
  std::size_t checked = 0;
  ForEachObservation(rec, [&](const Observation& o) {
    EXPECT_GT(o.in_cam.z(), 0);
    EXPECT_NEAR((o.projected - o.point2d.xy).norm(), 0, 1e-9)
        << "point " << o.point.id << " image " << o.image.id;
    EXPECT_EQ(o.point2d.point3d_id, static_cast<std::int64_t>(o.point.id));
    ++checked;
  });
  EXPECT_EQ(checked, 4u);  // the view on the unregistered camera is gone
  // Camera 3: f 80, t (0, 0, -5), X1 = (0.5, -0.5, -5): p = (0.05, -0.05), pixel (4, -4) from
  // the centre (19.5, 9.5) of the 40x20 image.
  EXPECT_NEAR((rec.images.at(4).points2d.at(0).xy - Eigen::Vector2d(23.5, 13.5)).norm(), 0, 1e-9);
  EXPECT_EQ(rec.cameras.at(3).width, 50);  // JPEG size from its header
  EXPECT_EQ(rec.cameras.at(3).height, 30);
  EXPECT_EQ(rec.cameras.at(4).width, 40);  // BMP size decoded by OpenCV
  EXPECT_EQ(rec.points[0].rgb, (Eigen::Matrix<std::uint8_t, 3, 1>(10, 20, 30)));
}

TEST_F(BundlerTest, CameraWithZeroFocalIsSkipped) {
  const Reconstruction rec = Read(Bundle());
  EXPECT_EQ(rec.images.size(), 3u);
  EXPECT_FALSE(rec.images.contains(2));  // camera index 1, f = 0 (b.jpg does not even exist)
  EXPECT_FALSE(rec.cameras.contains(2));
  EXPECT_EQ(rec.images.at(3).name, "c.jpg");
  ASSERT_EQ(rec.points[0].track.size(), 2u);  // its view on camera 1 is dropped
  EXPECT_EQ(rec.points[0].track[0].image_id, 1u);
  EXPECT_EQ(rec.points[0].track[1].image_id, 3u);
  EXPECT_EQ(rec.points[0].track[1].point2d_idx, 0u);
  EXPECT_EQ(rec.points[1].track[0].image_id, 3u);
  EXPECT_EQ(rec.points[1].track[0].point2d_idx, 1u);  // appended after point 0's observation
}

TEST_F(BundlerTest, MalformedFiles) {
  std::string bundle = Bundle();
  EXPECT_THAT(InputErrorOf([&] { Read(bundle.substr(bundle.find('\n') + 1)); }),
              AllOf(HasSubstr("bundle.out:1:"), HasSubstr("# Bundle file v0.3")));

  std::string bad = bundle;
  bad.replace(bad.find("100 0.1"), 3, "abc");
  EXPECT_THAT(InputErrorOf([&] { Read(bad); }),
              AllOf(HasSubstr("bundle.out:3:"), HasSubstr("camera 0: f"), HasSubstr("'abc'")));

  EXPECT_THAT(InputErrorOf([&] { Read(bundle.substr(0, bundle.size() - 8)); }),
              AllOf(HasSubstr("bundle.out:"), HasSubstr("file ends")));

  bad = bundle;
  bad.replace(bad.find("3 0 4 -4"), 1, "9");
  EXPECT_THAT(InputErrorOf([&] { Read(bad); }), HasSubstr("view names camera 9"));

  bad = bundle;
  bad.replace(bad.find("4 2\n"), 1, "5");
  EXPECT_THAT(InputErrorOf([&] { Read(bad); }),
              AllOf(HasSubstr("bundle.out:2:"), HasSubstr("names only 4 images")));

  bad = bundle;
  bad.replace(bad.find("10 20 30"), 2, "-1");
  EXPECT_THAT(InputErrorOf([&] { Read(bad); }), HasSubstr("0-255"));

  EXPECT_THAT(InputErrorOf([&] { Read(bundle + "7\n"); }), HasSubstr("after the last point"));

  // R of camera 3 scaled by two is no rotation.
  bad = bundle;
  const std::string cam3 =
      CameraText(80, 0, 0, Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, -5));
  bad.replace(bad.find(cam3), cam3.size(),
              CameraText(80, 0, 0, 2 * Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, -5)));
  EXPECT_THAT(InputErrorOf([&] { Read(bad); }), HasSubstr("camera 3: R is not a rotation"));

  fs::remove(scratch_ / "c.jpg");
  EXPECT_THAT(InputErrorOf([&] { Read(bundle); }),
              AllOf(HasSubstr("c.jpg"), HasSubstr("camera 2")));
  EXPECT_THAT(InputErrorOf([&] {
                ReadBundler(scratch_ / "bundle.out", scratch_ / "missing.txt", scratch_.path());
              }),
              HasSubstr("missing.txt: cannot open"));
}

}  // namespace
}  // namespace sextant
