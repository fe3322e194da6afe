#include "sextant/localize/frame_camera.h"

#include <string>
#include <vector>

#include <fmt/format.h>

#include "sextant/core/error.h"

namespace sextant {

Camera FrameCamera(const KeypointMap& map, const Camera* given, int width, int height) {
  if (given != nullptr) {
    Camera c = *given;
    c.width = width;
    c.height = height;
    if (std::string problem = c.Validate(); !problem.empty()) {
      throw InputError("the given intrinsics: " + problem);
    }
    return c;
  }
  if (map.images.empty()) {
    throw InputError("the map records no training camera: give the camera's intrinsics");
  }
  const Camera& c = map.images.front().camera;
  if (c.width != width || c.height != height) {
    throw InputError(fmt::format(
        "the frames are {}x{} but the map's training camera is {}x{}: give the camera's "
        "intrinsics",
        width, height, c.width, c.height));
  }
  return c;
}

}  // namespace sextant
