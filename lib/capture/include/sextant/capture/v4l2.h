// A V4L2 camera as a FrameSource: mmap streaming, GREY/YUYV/MJPEG to grey, buffer timestamps,
// and reopening with exponential backoff when the camera goes away.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "sextant/capture/frame_source.h"
#include "sextant/capture/v4l2_device.h"

namespace sextant {

enum class V4l2PixelFormat : std::uint8_t {
  kAuto,  // the first offered of GREY, YUYV, MJPEG that gives the requested size
  kGrey,
  kYuyv,
  kMjpeg,
};
const char* V4l2PixelFormatName(V4l2PixelFormat format);  // "auto", "GREY", "YUYV", "MJPEG"
// From "auto", "GREY", "YUYV" or "MJPEG" (any case); false for anything else.
bool ParseV4l2PixelFormat(const std::string& text, V4l2PixelFormat* format);

struct V4l2Options {
  // The device node; with a V4l2Device given to OpenV4l2, only the name it reports.
  std::string device = "/dev/video0";
  int width = 640, height = 480;  // the driver must give exactly this size
  double fps = 30;                // requested with S_PARM; the driver's answer is nominal_fps()
  V4l2PixelFormat format = V4l2PixelFormat::kAuto;
  int buffers = 4;  // mmap buffers requested (the driver may give fewer, at least 2)
  int reopen_min_ms = 100, reopen_max_ms = 5000;  // backoff between reopen attempts

  void Check() const;  // throws InputError naming the bad field (v4l2.<field>)
};

// Opens and starts streaming. Throws InputError naming the device when it cannot be opened (with
// the errno text), is not a streaming capture device, offers none of GREY/YUYV/MJPEG, or the
// driver adjusts the size; never after that (later failures go through the reopen loop).
std::unique_ptr<FrameSource> OpenV4l2(const V4l2Options& options,
                                      std::unique_ptr<V4l2Device> device);
// The system device (CreateSystemV4l2Device) at options.device.
std::unique_ptr<FrameSource> OpenV4l2(const V4l2Options& options);

}  // namespace sextant
