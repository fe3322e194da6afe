#include "source.h"

#include "sextant/capture/replay.h"
#include "sextant/capture/v4l2.h"
#include "sextant/core/error.h"
#include "sextant/fake_camera/device_string.h"

namespace sextant::daemon {
namespace {

std::unique_ptr<V4l2Device> CreateDevice(const CameraConfig& camera) {
  try {
    return CreateV4l2DeviceFor(camera.v4l2.device);
  } catch (const InputError& e) {
    throw InputError(camera.field + "source.v4l2.device: " + e.what());
  }
}

}  // namespace

std::unique_ptr<FrameSource> OpenSource(const CameraConfig& camera, DropPolicy policy) {
  if (camera.source == SourceType::kReplay) {
    // Lossless back-pressure promises every frame: the replay must not drop late ones.
    ReplayOptions replay = camera.replay;
    replay.drop_late = replay.drop_late && policy == DropPolicy::kNewestWins;
    return OpenReplay(replay);
  }
  return OpenV4l2(camera.v4l2, CreateDevice(camera));
}

}  // namespace sextant::daemon
