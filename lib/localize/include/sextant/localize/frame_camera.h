// Which camera the frames to localize come from: given intrinsics, or the map's training camera.
// One rule for `sextant locate` and sextantd.
#pragma once

#include "sextant/core/camera.h"
#include "sextant/map/keypoint_map.h"

namespace sextant {

// `given` (when not null) with the frames' size, checked; else the map's first training camera,
// which must have the frames' size. Throws InputError saying what is wrong and that the
// camera's intrinsics should be given.
Camera FrameCamera(const KeypointMap& map, const Camera* given, int width, int height);

}  // namespace sextant
