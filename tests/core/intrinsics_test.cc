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
  EXPECT_THAT(ErrorOf("525,526,319.5,239.5,0.1"), HasSubstr("got 5"));
  EXPECT_THAT(ErrorOf(""), HasSubstr("got 0"));
  EXPECT_THAT(ErrorOf("0,526,319.5,239.5"), HasSubstr("fx and fy must be positive"));
  EXPECT_THAT(ErrorOf("525,526,-1,239.5"), HasSubstr("cx and cy must be >= 0"));
}

}  // namespace
}  // namespace sextant
