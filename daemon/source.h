// The daemon's frame source from its configuration: a replay or a V4L2 camera.
#pragma once

#include <memory>

#include "config.h"
#include "sextant/capture/frame_source.h"

namespace sextant::daemon {

// Opens and starts it. Throws InputError naming the device when it cannot.
std::unique_ptr<FrameSource> OpenSource(const DaemonConfig& config);

}  // namespace sextant::daemon
