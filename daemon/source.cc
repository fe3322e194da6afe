#include "source.h"

#include "sextant/capture/replay.h"
#include "sextant/capture/v4l2.h"

namespace sextant::daemon {

std::unique_ptr<FrameSource> OpenSource(const DaemonConfig& config) {
  if (config.source == SourceType::kReplay) {
    // Lossless back-pressure promises every frame: the replay must not drop late ones.
    ReplayOptions replay = config.replay;
    replay.drop_late = replay.drop_late && config.pipeline.policy == DropPolicy::kNewestWins;
    return OpenReplay(replay);
  }
  return OpenV4l2(config.v4l2);
}

}  // namespace sextant::daemon
