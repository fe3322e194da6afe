// The fake camera chosen by a V4L2 device string, so that configurations and command lines can
// name it where they name /dev/videoN.
#pragma once

#include <memory>
#include <string>
#include <string_view>

#include "sextant/fake_camera/fake_v4l2_device.h"

namespace sextant {

// Device strings that name the fake camera start with this.
inline constexpr std::string_view kFakeV4l2DevicePrefix = "fake:";
inline bool IsFakeV4l2DeviceString(std::string_view device) {
  return device.starts_with(kFakeV4l2DevicePrefix);
}

// The fake's options from a device string "fake:<frames>?key=value&key=value", where <frames> is
// a replay path (MakeReplayFrameGenerator) or empty for the pattern. Keys:
//   formats=GREY,YUYV,MJPEG,RGB3   offered formats in order (default YUYV,MJPEG)
//   sizes=WxH[,WxH...]             offered sizes (default: the frames' size; pattern 640x480)
//   max_fps=F  paced=0|1  padding=BYTES  quality=1..100  buffers=N
//   unplug_at=FRAME  unplug_ms=MS  unplug_every=FRAMES  corrupt=FRAME[,FRAME...]
// Throws InputError naming the device and the bad key or value.
FakeV4l2Options ParseFakeV4l2DeviceString(const std::string& device);

// The device behind a device string: the fake camera for "fake:...", else the system's V4L2
// (which opens the node itself). Throws InputError like ParseFakeV4l2DeviceString.
std::unique_ptr<V4l2Device> CreateV4l2DeviceFor(const std::string& device);

}  // namespace sextant
