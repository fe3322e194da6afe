// FrameCamera: the one rule for which camera the frames come from (sextant locate, sextantd).
#include "sextant/localize/frame_camera.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "sextant/core/error.h"
#include "sextant/testing/errors.h"

namespace sextant {
namespace {

using ::testing::HasSubstr;

std::string ErrorOf(const KeypointMap& map, const Camera* given, int width, int height) {
  return testing::InputErrorOf([&] { FrameCamera(map, given, width, height); });
}

TEST(FrameCameraTest, GivenIntrinsicsWinAndTakeTheFramesSize) {
  KeypointMap map;
  const Camera given = CameraFromIntrinsics(500, 510, 320, 240, 0, 0, 0, 0, 0, 0);
  EXPECT_EQ(given.model, CameraModel::kPinhole);
  const Camera c = FrameCamera(map, &given, 640, 480);
  EXPECT_EQ(c.width, 640);
  EXPECT_EQ(c.height, 480);
  EXPECT_DOUBLE_EQ(c.fy, 510);
  EXPECT_EQ(CameraFromIntrinsics(500, 500, 320, 240, -0.1, 0, 0, 0, 640, 480).model,
            CameraModel::kOpenCV);
  const Camera bad = CameraFromIntrinsics(500, -1, 320, 240, 0, 0, 0, 0, 0, 0);
  EXPECT_THAT(ErrorOf(map, &bad, 640, 480), HasSubstr("the given intrinsics"));
}

TEST(FrameCameraTest, OtherwiseTheMapsTrainingCameraOfTheSameSize) {
  KeypointMap map;
  EXPECT_THAT(ErrorOf(map, nullptr, 640, 480), HasSubstr("no training camera"));
  TrainingImage image;
  image.camera = CameraFromIntrinsics(400, 400, 160, 120, 0, 0, 0, 0, 320, 240);
  map.images.push_back(image);
  EXPECT_DOUBLE_EQ(FrameCamera(map, nullptr, 320, 240).fx, 400);
  EXPECT_THAT(ErrorOf(map, nullptr, 640, 480),
              HasSubstr("the frames are 640x480 but the map's training camera is 320x240"));
}

}  // namespace
}  // namespace sextant
