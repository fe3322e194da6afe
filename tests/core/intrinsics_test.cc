#include "sextant/core/intrinsics.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <map>
#include <string>

#include "sextant/core/error.h"
#include "sextant/testing/errors.h"

namespace sextant {
namespace {

std::string ErrorOf(const std::string& text) {
  return testing::InputErrorOf([&] { ParseIntrinsics(text); });
}

TEST(IntrinsicsTest, FourValuesArePinholeEightOpenCV) {
  const Camera pinhole = ParseIntrinsics("525,526,319.5,239.5");
  EXPECT_EQ(pinhole.model, CameraModel::kPinhole);
  EXPECT_DOUBLE_EQ(pinhole.fy, 526);
  EXPECT_DOUBLE_EQ(pinhole.cx, 319.5);
  const Camera opencv = ParseIntrinsics("500,500,320,240,0.1,-0.2,0.001,0.002");
  EXPECT_EQ(opencv.model, CameraModel::kOpenCV);
  EXPECT_DOUBLE_EQ(opencv.k2, -0.2);
  EXPECT_DOUBLE_EQ(opencv.p2, 0.002);
}

TEST(IntrinsicsTest, TheFormattedTextReadsBack) {
  Camera c;
  c.model = CameraModel::kOpenCV;
  c.fx = 520.123456789012;
  c.fy = 522;
  c.cx = 327.5;
  c.cy = 236;
  c.k1 = -0.12;
  c.p2 = -0.0008;
  EXPECT_EQ(FormatIntrinsics(c), "520.123456789,522,327.5,236,-0.12,0,0,-0.0008");
  const Camera back = ParseIntrinsics(FormatIntrinsics(c));
  EXPECT_NEAR(back.fx, c.fx, 1e-9);
  EXPECT_EQ(back.p2, c.p2);
  const std::map<std::string, double> fields = IntrinsicsFields(c);
  EXPECT_EQ(fields.size(), 8u);
  EXPECT_EQ(fields.at("cx"), 327.5);
  EXPECT_EQ(fields.at("k1"), -0.12);
}

TEST(IntrinsicsTest, BadTextSaysWhatIsWrong) {
  using ::testing::HasSubstr;
  EXPECT_THAT(ErrorOf("525,526,x,239.5"), HasSubstr("intrinsics: 'x' is not a number"));
  EXPECT_THAT(ErrorOf("525,,319.5,239.5"), HasSubstr("'' is not a number"));
  EXPECT_THAT(ErrorOf("525,526,319.5px,239.5"), HasSubstr("'319.5px' is not a number"));
  EXPECT_THAT(ErrorOf("525,nan,319.5,239.5"), HasSubstr("nan is not finite"));
  EXPECT_THAT(ErrorOf("525,526,319.5"), HasSubstr("expected 4 values"));
  EXPECT_THAT(ErrorOf("FOV:1,2,3,4,5"), HasSubstr("camera model FOV is not one Sextant reads"));
  EXPECT_THAT(ErrorOf("fisheye:300,300,320,240,0.1"),
              HasSubstr("OPENCV_FISHEYE takes 8 values (fx, fy, cx, cy, k1, k2, k3, k4), got 5"));
  EXPECT_THAT(ErrorOf("SIMPLE_RADIAL:300,320,x,0.1"), HasSubstr("expected f, cx, cy, k"));
  EXPECT_THAT(ErrorOf("525,526,319.5,239.5,0.1"), HasSubstr("got 5"));
  EXPECT_THAT(ErrorOf(""), HasSubstr("got 0"));
  EXPECT_THAT(ErrorOf("0,526,319.5,239.5"), HasSubstr("focal lengths must be positive"));
  EXPECT_THAT(ErrorOf("525,526,-1,239.5"), HasSubstr("cx and cy must be >= 0"));
}

TEST(IntrinsicsTest, EveryModelHasATextThatReadsBack) {
  const Camera full =
      ParseIntrinsics("517.3,516.5,318.6,255.3,0.2624,-0.9531,-0.0054,0.0026,1.1633");
  EXPECT_EQ(full.model, CameraModel::kFullOpenCV);
  EXPECT_DOUBLE_EQ(full.k3, 1.1633);
  EXPECT_EQ(full.k4, 0);
  EXPECT_EQ(FormatIntrinsics(full), "517.3,516.5,318.6,255.3,0.2624,-0.9531,-0.0054,0.0026,1.1633");
  const Camera rational = ParseIntrinsics("600,600,639.5,359.5,0.1,0.002,0,0,0,0.5,0.01,0");
  EXPECT_EQ(rational.model, CameraModel::kFullOpenCV);
  EXPECT_DOUBLE_EQ(rational.k4, 0.5);
  EXPECT_EQ(ParseIntrinsics(FormatIntrinsics(rational)), rational);
  const Camera fisheye = ParseIntrinsics("fisheye:270,270,423.5,399.5,-0.0079,0.0431,-0.041,0.008");
  EXPECT_EQ(fisheye.model, CameraModel::kOpenCVFisheye);
  EXPECT_DOUBLE_EQ(fisheye.k4, 0.008);
  EXPECT_EQ(FormatIntrinsics(fisheye),
            "OPENCV_FISHEYE:270,270,423.5,399.5,-0.0079,0.0431,-0.041,0.008");
  EXPECT_EQ(ParseIntrinsics(FormatIntrinsics(fisheye)), fisheye);
  // A radial-only fisheye is written in the general form, which projects the same.
  const Camera simple = ParseIntrinsics("simple_radial_fisheye:270,423.5,399.5,-0.02");
  EXPECT_EQ(simple.model, CameraModel::kSimpleRadialFisheye);
  const Camera general = ParseIntrinsics(FormatIntrinsics(simple));
  EXPECT_EQ(general.model, CameraModel::kOpenCVFisheye);
  EXPECT_EQ(general.ImageFromCam({0.3, 0.2, 1}), simple.ImageFromCam({0.3, 0.2, 1}));
  const Camera prism = ParseIntrinsics(
      "THIN_PRISM_FISHEYE:286,287,423.5,399.5,-0.01,0.04,2e-4,-3e-4,-0.01,0,1e-3,-8e-4");
  EXPECT_EQ(prism.sy1, -8e-4);
  EXPECT_EQ(ParseIntrinsics(FormatIntrinsics(prism)), prism);
}

TEST(IntrinsicsTest, NamedFieldsReadBackAndForeignOnesAreRefused) {
  const Camera fisheye = ParseIntrinsics("fisheye:270,271,423.5,399.5,-0.0079,0.0431,-0.041,0.008");
  const std::map<std::string, double> fields = IntrinsicsFields(fisheye);
  EXPECT_EQ(fields.size(), 8u);
  EXPECT_EQ(fields.at("k4"), 0.008);
  EXPECT_EQ(CameraFromFields(CameraModel::kOpenCVFisheye, fields), fisheye);
  // Without a model, the terms choose it.
  EXPECT_EQ(CameraFromFields(std::nullopt, {{"fx", 5}, {"fy", 5}, {"cx", 2}, {"cy", 2}}).model,
            CameraModel::kPinhole);
  EXPECT_EQ(
      CameraFromFields(std::nullopt, {{"fx", 5}, {"fy", 5}, {"cx", 2}, {"cy", 2}, {"k1", 0.1}})
          .model,
      CameraModel::kOpenCV);
  EXPECT_EQ(
      CameraFromFields(std::nullopt, {{"fx", 5}, {"fy", 5}, {"cx", 2}, {"cy", 2}, {"k3", 0.1}})
          .model,
      CameraModel::kFullOpenCV);
  EXPECT_THAT(testing::InputErrorOf([] {
                CameraFromFields(CameraModel::kOpenCVFisheye,
                                 {{"fx", 5}, {"fy", 5}, {"cx", 2}, {"cy", 2}, {"p1", 0.1}});
              }),
              ::testing::HasSubstr("OPENCV_FISHEYE has no field p1"));
}

}  // namespace
}  // namespace sextant
