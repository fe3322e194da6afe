#include "source.h"

#include "sextant/capture/replay.h"
#include "sextant/capture/v4l2.h"
#include "sextant/core/error.h"
#include "sextant/fake_camera/device_string.h"

namespace sextant::daemon {
namespace {

std::unique_ptr<V4l2Device> CreateDevice(const std::string& device) {
  try {
    return CreateV4l2DeviceFor(device);
  } catch (const InputError& e) {
    throw InputError(std::string("source.v4l2.device: ") + e.what());
  }
}

}  // namespace

std::unique_ptr<FrameSource> OpenSource(const DaemonConfig& config) {
  if (config.source == SourceType::kReplay) {
    // Lossless back-pressure promises every frame: the replay must not drop late ones.
    ReplayOptions replay = config.replay;
    replay.drop_late = replay.drop_late && config.pipeline.policy == DropPolicy::kNewestWins;
    return OpenReplay(replay);
  }
  return OpenV4l2(config.v4l2, CreateDevice(config.v4l2.device));
}

}  // namespace sextant::daemon
