// The daemon's frame source from its configuration: a replay, a V4L2 camera, or the fake
// camera when source.v4l2.device starts with "fake:" (docs/daemon.md, "Fake camera").
#pragma once

#include <memory>

#include "config.h"
#include "sextant/capture/frame_source.h"

namespace sextant::daemon {

// Opens and starts a camera's source for a pipeline with `policy`. Throws InputError naming the
// field (source.v4l2.device: ...) or the device when it cannot.
std::unique_ptr<FrameSource> OpenSource(const CameraConfig& camera, DropPolicy policy);

}  // namespace sextant::daemon
