// The fake camera's controls: its options, open and close, unplugging, and the ioctls that
// describe and set the format and the rate. The buffers and frames are in
// fake_v4l2_streaming.cc.
#include "sextant/fake_camera/fake_v4l2_device.h"

#include <fmt/format.h>
#include <linux/videodev2.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>

#include "fake_v4l2_buffer.h"
#include "frame_writer.h"
#include "sextant/core/clock.h"
#include "sextant/core/error.h"

namespace sextant {

void FakeV4l2Options::Check() const {
  if (!generator) throw InputError("fake.generator is not set");
  for (const FakeV4l2Format& format : formats) {
    if (!internal::IsFakeFourcc(format.fourcc)) {
      throw InputError(fmt::format("fake.formats: unsupported fourcc 0x{:08x}", format.fourcc));
    }
    if (format.sizes.empty()) throw InputError("fake.formats: a format has no sizes");
    for (const cv::Size& size : format.sizes) {
      if (size.width < 2 || size.height < 1 || size.width > 16384 || size.height > 16384 ||
          size.width % 2 != 0) {
        throw InputError(
            fmt::format("fake.formats: size {}x{} (width must be even, both in [2, 16384])",
                        size.width, size.height));
      }
    }
  }
  if (!(max_fps >= 1 && max_fps <= 1000)) {
    throw InputError(fmt::format("fake.max_fps must be in [1, 1000], got {}", max_fps));
  }
  if (row_padding < 0 || row_padding > 4096) {
    throw InputError(fmt::format("fake.row_padding must be in [0, 4096], got {}", row_padding));
  }
  if (jpeg_quality < 1 || jpeg_quality > 100) {
    throw InputError(fmt::format("fake.jpeg_quality must be in [1, 100], got {}", jpeg_quality));
  }
  if (max_buffers < 2 || max_buffers > 32) {
    throw InputError(fmt::format("fake.max_buffers must be in [2, 32], got {}", max_buffers));
  }
  if (unplug_at_frame < -1) throw InputError("fake.unplug_at_frame must be >= -1");
  if (unplug_ms < 0) throw InputError("fake.unplug_ms must be >= 0");
  if (unplug_every < 0) throw InputError("fake.unplug_every must be >= 0");
}

FakeV4l2Device::FakeV4l2Device(FakeV4l2Options options) : options_(std::move(options)) {
  options_.Check();
  next_unplug_frame_ = options_.unplug_at_frame;
  if (options_.formats.empty()) {
    const cv::Mat first = options_.generator(0);
    if (first.empty()) throw InputError("fake.generator: frame 0 is empty");
    options_.formats = {{V4L2_PIX_FMT_YUYV, {first.size()}}, {V4L2_PIX_FMT_MJPEG, {first.size()}}};
    options_.Check();  // the generator's size must suit YUYV too
  }
  writer_ = std::make_unique<internal::FakeFrameWriter>(options_.jpeg_quality);
  // The driver's default format: the first offered, at its first size.
  v4l2_format format{};
  format.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  format.fmt.pix.pixelformat = options_.formats[0].fourcc;
  format.fmt.pix.width = static_cast<std::uint32_t>(options_.formats[0].sizes[0].width);
  format.fmt.pix.height = static_cast<std::uint32_t>(options_.formats[0].sizes[0].height);
  SetFormat(&format, true);
  fps_ = std::min(30.0, options_.max_fps);
  stats_.fps = fps_;
}

FakeV4l2Device::~FakeV4l2Device() { Close(); }

int FakeV4l2Device::Open(const std::string& /*path*/) {
  if (open_) return EBUSY;
  if (unplugged()) {
    ++stats_.failed_opens;
    return ENOENT;
  }
  unplugged_.store(false);  // a timed replug has passed
  open_ = true;
  session_ = kill_generation_.load();
  ++stats_.opens;
  return 0;
}

void FakeV4l2Device::Close() {
  if (!open_) return;
  StreamOff();
  FreeBuffers();
  open_ = false;
  ++stats_.closes;
}

bool FakeV4l2Device::SessionDead() const { return kill_generation_.load() != session_; }

void FakeV4l2Device::Unplug(int replug_after_ms) {
  replug_at_ns_.store(
      replug_after_ms > 0 ? MonotonicNs() + std::int64_t{replug_after_ms} * 1'000'000 : 0);
  unplugged_.store(true);
  kill_generation_.fetch_add(1);
}

void FakeV4l2Device::Replug() {
  replug_at_ns_.store(0);
  unplugged_.store(false);
}

bool FakeV4l2Device::unplugged() const {
  if (!unplugged_.load()) return false;
  const std::int64_t replug_at = replug_at_ns_.load();
  return replug_at == 0 || MonotonicNs() < replug_at;
}

int FakeV4l2Device::Ioctl(unsigned long request, void* arg) {
  if (!open_) return EBADF;
  if (SessionDead()) return ENODEV;
  switch (request) {
    case VIDIOC_QUERYCAP: {
      auto* capability = static_cast<v4l2_capability*>(arg);
      *capability = {};
      std::snprintf(reinterpret_cast<char*>(capability->driver), sizeof(capability->driver),
                    "sextant-fake");
      std::snprintf(reinterpret_cast<char*>(capability->card), sizeof(capability->card),
                    "Sextant fake UVC camera");
      std::snprintf(reinterpret_cast<char*>(capability->bus_info), sizeof(capability->bus_info),
                    "fake:0");
      capability->version = 0x060100;
      capability->device_caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
      capability->capabilities = capability->device_caps | V4L2_CAP_DEVICE_CAPS;
      return 0;
    }
    case VIDIOC_ENUM_FMT: {
      auto* description = static_cast<v4l2_fmtdesc*>(arg);
      if (description->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return EINVAL;
      if (description->index >= options_.formats.size()) return EINVAL;
      const std::uint32_t fourcc = options_.formats[description->index].fourcc;
      description->pixelformat = fourcc;
      description->flags = fourcc == V4L2_PIX_FMT_MJPEG ? V4L2_FMT_FLAG_COMPRESSED : 0;
      std::snprintf(reinterpret_cast<char*>(description->description),
                    sizeof(description->description), "%s",
                    internal::FakeFourccDescription(fourcc));
      return 0;
    }
    case VIDIOC_ENUM_FRAMESIZES: {
      auto* size = static_cast<v4l2_frmsizeenum*>(arg);
      for (const FakeV4l2Format& format : options_.formats) {
        if (format.fourcc != size->pixel_format) continue;
        if (size->index >= format.sizes.size()) return EINVAL;
        size->type = V4L2_FRMSIZE_TYPE_DISCRETE;
        size->discrete.width = static_cast<std::uint32_t>(format.sizes[size->index].width);
        size->discrete.height = static_cast<std::uint32_t>(format.sizes[size->index].height);
        return 0;
      }
      return EINVAL;
    }
    case VIDIOC_G_FMT: {
      auto* format = static_cast<v4l2_format*>(arg);
      if (format->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return EINVAL;
      format->fmt.pix.pixelformat = pixel_format_;
      format->fmt.pix.width = static_cast<std::uint32_t>(width_);
      format->fmt.pix.height = static_cast<std::uint32_t>(height_);
      return SetFormat(format, false);
    }
    case VIDIOC_TRY_FMT:
      return SetFormat(arg, false);
    case VIDIOC_S_FMT:
      return SetFormat(arg, true);
    case VIDIOC_S_PARM:
    case VIDIOC_G_PARM: {
      auto* parameters = static_cast<v4l2_streamparm*>(arg);
      if (parameters->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return EINVAL;
      v4l2_fract& period = parameters->parm.capture.timeperframe;
      if (request == VIDIOC_S_PARM) {
        if (stats_.streaming) return EBUSY;
        const double fps = period.numerator > 0 && period.denominator > 0
                               ? static_cast<double>(period.denominator) / period.numerator
                               : 30.0;
        fps_ = std::clamp(fps, 1.0, options_.max_fps);
        stats_.fps = fps_;
      }
      parameters->parm.capture = {};
      parameters->parm.capture.capability = V4L2_CAP_TIMEPERFRAME;
      if (std::abs(fps_ - std::round(fps_)) < 1e-9) {
        period = {1, static_cast<std::uint32_t>(std::lround(fps_))};
      } else {
        period = {1000, static_cast<std::uint32_t>(std::lround(fps_ * 1000))};
      }
      return 0;
    }
    case VIDIOC_REQBUFS:
      return RequestBuffers(arg);
    case VIDIOC_QUERYBUF:
      return QueryBuffer(arg);
    case VIDIOC_QBUF:
      return QueueBuffer(arg);
    case VIDIOC_DQBUF:
      return DequeueBuffer(arg);
    case VIDIOC_STREAMON:
    case VIDIOC_STREAMOFF: {
      if (*static_cast<int*>(arg) != V4L2_BUF_TYPE_VIDEO_CAPTURE) return EINVAL;
      if (request == VIDIOC_STREAMON) return StreamOn();
      StreamOff();
      return 0;
    }
    default:
      return ENOTTY;
  }
}

int FakeV4l2Device::SetFormat(void* arg, bool apply) {
  auto* format = static_cast<v4l2_format*>(arg);
  if (format->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return EINVAL;
  if (apply && !buffers_.empty()) return EBUSY;
  v4l2_pix_format& pix = format->fmt.pix;
  // Like UVC: an unknown format becomes the default one, a size the nearest offered one.
  const FakeV4l2Format* chosen = &options_.formats[0];
  for (const FakeV4l2Format& offered : options_.formats) {
    if (offered.fourcc == pix.pixelformat) chosen = &offered;
  }
  cv::Size best = chosen->sizes[0];
  long best_distance = std::numeric_limits<long>::max();
  for (const cv::Size& size : chosen->sizes) {
    const long distance = std::labs(static_cast<long>(pix.width) - size.width) +
                          std::labs(static_cast<long>(pix.height) - size.height);
    if (distance < best_distance) {
      best_distance = distance;
      best = size;
    }
  }
  const internal::FrameLayout layout =
      internal::FakeFrameLayout(chosen->fourcc, best, options_.row_padding);
  pix.pixelformat = chosen->fourcc;
  pix.width = static_cast<std::uint32_t>(best.width);
  pix.height = static_cast<std::uint32_t>(best.height);
  pix.field = V4L2_FIELD_NONE;
  pix.bytesperline = static_cast<std::uint32_t>(layout.bytesperline);
  pix.sizeimage = static_cast<std::uint32_t>(layout.sizeimage);
  pix.colorspace = V4L2_COLORSPACE_SRGB;
  if (apply) {
    pixel_format_ = chosen->fourcc;
    width_ = best.width;
    height_ = best.height;
    bytesperline_ = layout.bytesperline;
    sizeimage_ = layout.sizeimage;
    stats_.pixel_format = pixel_format_;
    stats_.width = width_;
    stats_.height = height_;
    stats_.bytesperline = bytesperline_;
  }
  return 0;
}

}  // namespace sextant
