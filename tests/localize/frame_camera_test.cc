// FrameCamera: the one rule for which camera the frames come from (sextant locate, sextantd).
#include "sextant/localize/frame_camera.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "sextant/core/error.h"
#include "sextant/core/intrinsics.h"
#include "sextant/testing/errors.h"

namespace sextant {
namespace {

using ::testing::HasSubstr;

std::string ErrorOf(const KeypointMap& map, const Camera* given, int width, int height) {
  return testing::InputErrorOf([&] { FrameCamera(map, given, width, height); });
}

TEST(FrameCameraTest, GivenIntrinsicsWinAndTakeTheFramesSize) {
  KeypointMap map;
  const Camera given = ParseIntrinsics("500,510,320,240");
  const Camera c = FrameCamera(map, &given, 640, 480);
  EXPECT_EQ(c.width, 640);
  EXPECT_EQ(c.height, 480);
  EXPECT_DOUBLE_EQ(c.fy, 510);
  Camera bad = given;
  bad.fy = -1;
  EXPECT_THAT(ErrorOf(map, &bad, 640, 480), HasSubstr("the given intrinsics"));
}

TEST(FrameCameraTest, OtherwiseTheMapsTrainingCameraOfTheSameSize) {
  KeypointMap map;
  EXPECT_THAT(ErrorOf(map, nullptr, 640, 480), HasSubstr("no training camera"));
  TrainingImage image;
  image.camera = Camera::FromParams(CameraModel::kPinhole, 320, 240, {400, 400, 160, 120});
  map.images.push_back(image);
  EXPECT_DOUBLE_EQ(FrameCamera(map, nullptr, 320, 240).fx, 400);
  EXPECT_THAT(ErrorOf(map, nullptr, 640, 480),
              HasSubstr("the frames are 640x480 but the map's training camera is 320x240"));
}

}  // namespace
}  // namespace sextant
