#include "sextant/capture/fake_v4l2_device.h"

#include <fmt/format.h>
#include <linux/videodev2.h>
#include <turbojpeg.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string_view>

#include "capture_internal.h"
#include "sextant/capture/replay.h"
#include "sextant/core/error.h"
#include "sextant/image/gray.h"
#include "sextant/internal/text_parse.h"

namespace sextant {
namespace {

using internal::MonotonicNs;

constexpr std::size_t kPage = 4096;

bool IsSupportedFourcc(std::uint32_t fourcc) {
  return fourcc == V4L2_PIX_FMT_GREY || fourcc == V4L2_PIX_FMT_YUYV ||
         fourcc == V4L2_PIX_FMT_MJPEG || fourcc == V4L2_PIX_FMT_RGB24;
}

int BytesPerPixel(std::uint32_t fourcc) {
  switch (fourcc) {
    case V4L2_PIX_FMT_GREY:
      return 1;
    case V4L2_PIX_FMT_YUYV:
      return 2;
    case V4L2_PIX_FMT_RGB24:
      return 3;
    default:
      return 0;  // compressed
  }
}

const char* FormatDescription(std::uint32_t fourcc) {
  switch (fourcc) {
    case V4L2_PIX_FMT_GREY:
      return "8-bit Greyscale";
    case V4L2_PIX_FMT_YUYV:
      return "YUYV 4:2:2";
    case V4L2_PIX_FMT_MJPEG:
      return "Motion-JPEG";
    case V4L2_PIX_FMT_RGB24:
      return "24-bit RGB 8-8-8";
    default:
      return "?";
  }
}

}  // namespace

struct FakeV4l2Device::Buffer {
  enum class State : std::uint8_t { kUser, kQueued, kDone };
  std::unique_ptr<std::uint8_t[]> memory;
  std::size_t length = 0;
  std::uint32_t offset = 0;  // the mmap cookie QUERYBUF reports
  State state = State::kUser;
  std::uint64_t order = 0;  // queue order while queued, fill order while done
  int maps = 0;
  std::uint32_t bytesused = 0, flags = 0, sequence = 0;
  std::int64_t timestamp_ns = 0;
  std::uint64_t frame_number = 0;
};

void FakeV4l2Options::Check() const {
  if (!generator) throw InputError("fake.generator is not set");
  for (const FakeV4l2Format& format : formats) {
    if (!IsSupportedFourcc(format.fourcc)) {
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
  jpeg_compressor_.reset(tjInitCompress());
  if (jpeg_compressor_ == nullptr) throw InputError("fake: cannot create a turbojpeg compressor");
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

void FakeV4l2Device::JpegCompressorDeleter::operator()(void* handle) const noexcept {
  tjDestroy(static_cast<tjhandle>(handle));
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
                    sizeof(description->description), "%s", FormatDescription(fourcc));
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
  const int pixel_bytes = BytesPerPixel(chosen->fourcc);
  const int bytesperline = pixel_bytes > 0 ? best.width * pixel_bytes + options_.row_padding : 0;
  const std::size_t sizeimage =
      pixel_bytes > 0
          ? static_cast<std::size_t>(bytesperline) * static_cast<std::size_t>(best.height)
          : static_cast<std::size_t>(tjBufSize(best.width, best.height, TJSAMP_422));
  pix.pixelformat = chosen->fourcc;
  pix.width = static_cast<std::uint32_t>(best.width);
  pix.height = static_cast<std::uint32_t>(best.height);
  pix.field = V4L2_FIELD_NONE;
  pix.bytesperline = static_cast<std::uint32_t>(bytesperline);
  pix.sizeimage = static_cast<std::uint32_t>(sizeimage);
  pix.colorspace = V4L2_COLORSPACE_SRGB;
  if (apply) {
    pixel_format_ = chosen->fourcc;
    width_ = best.width;
    height_ = best.height;
    bytesperline_ = bytesperline;
    sizeimage_ = sizeimage;
    stats_.pixel_format = pixel_format_;
    stats_.width = width_;
    stats_.height = height_;
    stats_.bytesperline = bytesperline_;
  }
  return 0;
}

int FakeV4l2Device::RequestBuffers(void* arg) {
  auto* request = static_cast<v4l2_requestbuffers*>(arg);
  if (request->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || request->memory != V4L2_MEMORY_MMAP) {
    return EINVAL;
  }
  if (stats_.streaming) return EBUSY;
  for (const auto& buffer : buffers_) {
    if (buffer->maps > 0) return EBUSY;  // as vb2 without orphaned-buffer support
  }
  FreeBuffers();
  request->capabilities = V4L2_BUF_CAP_SUPPORTS_MMAP;
  if (request->count == 0) return 0;
  const auto count = std::clamp<std::uint32_t>(request->count, 2,
                                               static_cast<std::uint32_t>(options_.max_buffers));
  std::size_t offset = 0;
  for (std::uint32_t i = 0; i < count; ++i) {
    auto buffer = std::make_unique<Buffer>();
    buffer->memory = std::make_unique<std::uint8_t[]>(sizeimage_);
    buffer->length = sizeimage_;
    buffer->offset = static_cast<std::uint32_t>(offset);
    offset += (sizeimage_ + kPage - 1) / kPage * kPage;
    buffers_.push_back(std::move(buffer));
  }
  request->count = count;
  stats_.buffers = static_cast<int>(count);
  return 0;
}

void FakeV4l2Device::FreeBuffers() {
  for (auto& buffer : buffers_) {
    if (buffer->maps > 0) retired_.push_back(std::move(buffer));
  }
  buffers_.clear();
  stats_.buffers = 0;
  stats_.queued = stats_.done = 0;
}

int FakeV4l2Device::QueryBuffer(void* arg) const {
  auto* out = static_cast<v4l2_buffer*>(arg);
  if (out->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || out->index >= buffers_.size()) return EINVAL;
  const Buffer& buffer = *buffers_[out->index];
  out->memory = V4L2_MEMORY_MMAP;
  out->length = static_cast<std::uint32_t>(buffer.length);
  out->m.offset = buffer.offset;
  out->bytesused = buffer.bytesused;
  out->flags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC;
  if (buffer.maps > 0) out->flags |= V4L2_BUF_FLAG_MAPPED;
  if (buffer.state == Buffer::State::kQueued) out->flags |= V4L2_BUF_FLAG_QUEUED;
  if (buffer.state == Buffer::State::kDone) out->flags |= V4L2_BUF_FLAG_DONE;
  return 0;
}

int FakeV4l2Device::QueueBuffer(void* arg) {
  auto* in = static_cast<v4l2_buffer*>(arg);
  if (in->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || in->memory != V4L2_MEMORY_MMAP ||
      in->index >= buffers_.size()) {
    return EINVAL;
  }
  Buffer& buffer = *buffers_[in->index];
  if (buffer.state != Buffer::State::kUser) return EINVAL;  // queued twice
  buffer.state = Buffer::State::kQueued;
  buffer.order = queue_order_++;
  ++stats_.queued;
  ++stats_.qbuf;
  in->flags = (in->flags & ~V4L2_BUF_FLAG_DONE) | V4L2_BUF_FLAG_QUEUED;
  return 0;
}

int FakeV4l2Device::DequeueBuffer(void* arg) {
  auto* out = static_cast<v4l2_buffer*>(arg);
  if (out->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || out->memory != V4L2_MEMORY_MMAP) return EINVAL;
  if (!stats_.streaming) return EINVAL;
  Produce(MonotonicNs(), !options_.paced);
  if (SessionDead()) return ENODEV;
  Buffer* oldest = nullptr;
  std::uint32_t index = 0;
  for (std::uint32_t i = 0; i < buffers_.size(); ++i) {
    Buffer* candidate = buffers_[i].get();
    if (candidate->state == Buffer::State::kDone &&
        (oldest == nullptr || candidate->order < oldest->order)) {
      oldest = candidate;
      index = i;
    }
  }
  if (oldest == nullptr) return EAGAIN;
  oldest->state = Buffer::State::kUser;
  --stats_.done;
  ++stats_.dqbuf;
  out->index = index;
  out->bytesused = oldest->bytesused;
  out->flags = oldest->flags;
  if (oldest->maps > 0) out->flags |= V4L2_BUF_FLAG_MAPPED;
  out->field = V4L2_FIELD_NONE;
  out->timestamp.tv_sec = static_cast<time_t>(oldest->timestamp_ns / 1'000'000'000);
  out->timestamp.tv_usec = static_cast<suseconds_t>((oldest->timestamp_ns % 1'000'000'000) / 1000);
  out->sequence = oldest->sequence;
  out->length = static_cast<std::uint32_t>(oldest->length);
  out->m.offset = oldest->offset;
  stats_.last_sequence = oldest->sequence;
  // The stamp as the reader sees it (microseconds), so tests can compare exactly.
  stats_.last_timestamp_ns = static_cast<std::int64_t>(out->timestamp.tv_sec) * 1'000'000'000 +
                             static_cast<std::int64_t>(out->timestamp.tv_usec) * 1000;
  stats_.last_frame_number = oldest->frame_number;
  return 0;
}

int FakeV4l2Device::StreamOn() {
  if (buffers_.empty()) return EINVAL;
  if (stats_.streaming) return 0;
  stats_.streaming = true;
  stream_start_ns_ = MonotonicNs();
  stream_frame_ = 0;
  return 0;
}

void FakeV4l2Device::StreamOff() {
  // As in V4L2: every buffer returns to the user, filled or not.
  stats_.streaming = false;
  for (auto& buffer : buffers_) buffer->state = Buffer::State::kUser;
  stats_.queued = stats_.done = 0;
}

void FakeV4l2Device::Produce(std::int64_t now_ns, bool one_now) {
  if (!stats_.streaming) return;
  const auto produce_one = [&](std::int64_t timestamp_ns) {
    if (next_unplug_frame_ >= 0 && next_frame_ >= static_cast<std::uint64_t>(next_unplug_frame_)) {
      next_unplug_frame_ =
          options_.unplug_every > 0 ? next_unplug_frame_ + options_.unplug_every : -1;
      Unplug(options_.unplug_ms);
      return false;
    }
    Buffer* target = nullptr;
    for (auto& buffer : buffers_) {
      if (buffer->state == Buffer::State::kQueued &&
          (target == nullptr || buffer->order < target->order)) {
        target = buffer.get();
      }
    }
    if (target != nullptr) {
      Fill(target, next_frame_, timestamp_ns);
      target->sequence = static_cast<std::uint32_t>(stream_frame_);
    } else {
      ++stats_.frames_dropped;  // nowhere to put it, as a real driver drops it
    }
    ++stream_frame_;
    ++next_frame_;
    ++stats_.frames_produced;
    return true;
  };
  if (!options_.paced) {
    if (one_now && stats_.done == 0 && stats_.queued > 0) produce_one(now_ns);
    return;
  }
  const double period_ns = 1e9 / fps_;
  for (;;) {
    const std::int64_t due_ns =
        stream_start_ns_ +
        static_cast<std::int64_t>(std::llround(static_cast<double>(stream_frame_) * period_ns));
    if (due_ns > now_ns || SessionDead()) return;
    if (!produce_one(due_ns)) return;
  }
}

void FakeV4l2Device::Fill(Buffer* buffer, std::uint64_t frame_number, std::int64_t timestamp_ns) {
  cv::Mat frame = options_.generator(frame_number);
  if (frame.empty()) frame = cv::Mat::zeros(height_, width_, CV_8UC1);
  if (frame.type() != CV_8UC1) {
    if (!ToGray(frame, &converted_)) converted_ = cv::Mat::zeros(height_, width_, CV_8UC1);
    frame = converted_;
  }
  if (frame.cols != width_ || frame.rows != height_) {
    cv::resize(frame, resized_, cv::Size(width_, height_), 0, 0, cv::INTER_AREA);
    frame = resized_;
  }
  const bool corrupt = std::find(options_.corrupt_frames.begin(), options_.corrupt_frames.end(),
                                 frame_number) != options_.corrupt_frames.end();
  std::uint8_t* out = buffer->memory.get();
  const auto line = static_cast<std::size_t>(bytesperline_);
  buffer->flags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC | V4L2_BUF_FLAG_TSTAMP_SRC_SOE;
  switch (pixel_format_) {
    case V4L2_PIX_FMT_GREY:
      for (int y = 0; y < height_; ++y) {
        std::memcpy(out + static_cast<std::size_t>(y) * line, frame.ptr<std::uint8_t>(y),
                    static_cast<std::size_t>(width_));
      }
      buffer->bytesused = static_cast<std::uint32_t>(sizeimage_);
      break;
    case V4L2_PIX_FMT_YUYV:
    case V4L2_PIX_FMT_RGB24: {
      const bool yuyv = pixel_format_ == V4L2_PIX_FMT_YUYV;
      for (int y = 0; y < height_; ++y) {
        const std::uint8_t* in = frame.ptr<std::uint8_t>(y);
        std::uint8_t* row = out + static_cast<std::size_t>(y) * line;
        for (int x = 0; x < width_; ++x) {
          if (yuyv) {
            row[2 * x] = in[x];
            row[2 * x + 1] = 128;  // neutral chroma: a grey scene
          } else {
            row[3 * x] = row[3 * x + 1] = row[3 * x + 2] = in[x];
          }
        }
      }
      buffer->bytesused = static_cast<std::uint32_t>(sizeimage_);
      break;
    }
    default: {  // MJPEG: 4:2:2 colour like a UVC camera's, so decoding takes the real path
      cv::cvtColor(frame, bgr_, cv::COLOR_GRAY2BGR);
      unsigned char* jpeg = out;
      unsigned long jpeg_size = static_cast<unsigned long>(buffer->length);
      if (tjCompress2(jpeg_compressor_.get(), bgr_.data, width_, static_cast<int>(bgr_.step[0]),
                      height_, TJPF_BGR, &jpeg, &jpeg_size, TJSAMP_422, options_.jpeg_quality,
                      TJFLAG_NOREALLOC) != 0) {
        jpeg_size = 0;
      }
      if (corrupt && jpeg_size > 64) {
        // A frame cut short with garbage in its middle, as a USB transfer error leaves it.
        jpeg_size /= 2;
        std::memset(out + jpeg_size / 2, 0xA5, 32);
      }
      buffer->bytesused = static_cast<std::uint32_t>(jpeg_size);
      break;
    }
  }
  if (corrupt && pixel_format_ != V4L2_PIX_FMT_MJPEG) buffer->flags |= V4L2_BUF_FLAG_ERROR;
  buffer->timestamp_ns = timestamp_ns;
  buffer->frame_number = frame_number;
  buffer->state = Buffer::State::kDone;
  buffer->order = frame_number;
  --stats_.queued;
  ++stats_.done;
}

int FakeV4l2Device::Mmap(std::size_t length, std::int64_t offset, void** address) {
  if (!open_) return EBADF;
  if (SessionDead()) return ENODEV;
  for (auto& buffer : buffers_) {
    if (static_cast<std::int64_t>(buffer->offset) != offset) continue;
    if (length > buffer->length) return EINVAL;
    ++buffer->maps;
    ++stats_.mapped;
    *address = buffer->memory.get();
    return 0;
  }
  return EINVAL;
}

int FakeV4l2Device::Munmap(void* address, std::size_t /*length*/) {
  const auto unmap = [&](std::vector<std::unique_ptr<Buffer>>& list, bool erase) {
    for (auto it = list.begin(); it != list.end(); ++it) {
      Buffer& buffer = **it;
      if (buffer.memory.get() != address || buffer.maps == 0) continue;
      --buffer.maps;
      --stats_.mapped;
      if (erase && buffer.maps == 0) list.erase(it);
      return true;
    }
    return false;
  };
  return unmap(buffers_, false) || unmap(retired_, true) ? 0 : EINVAL;
}

int FakeV4l2Device::Poll(int timeout_ms, bool* readable) {
  *readable = false;
  if (!open_) return EBADF;
  if (SessionDead()) return ENODEV;
  if (!stats_.streaming) {
    *readable = true;  // POLLERR, as V4L2 reports it when not streaming
    return 0;
  }
  std::int64_t now_ns = MonotonicNs();
  Produce(now_ns, !options_.paced);
  if (SessionDead()) return ENODEV;
  if (stats_.done > 0) {
    *readable = true;
    return 0;
  }
  const std::int64_t deadline_ns = now_ns + std::int64_t{timeout_ms} * 1'000'000;
  if (options_.paced && stats_.queued > 0) {
    const std::int64_t due_ns =
        stream_start_ns_ +
        static_cast<std::int64_t>(std::llround(static_cast<double>(stream_frame_) * 1e9 / fps_));
    if (due_ns <= deadline_ns) {
      internal::SleepUntilMonotonic(due_ns);
      Produce(std::max(due_ns, MonotonicNs()), false);
      if (SessionDead()) return ENODEV;
      *readable = stats_.done > 0;
      return 0;
    }
  }
  internal::SleepUntilMonotonic(deadline_ns);  // nothing can arrive before the timeout
  return SessionDead() ? ENODEV : 0;
}

FrameGenerator MakeReplayFrameGenerator(const std::filesystem::path& path) {
  ReplayOptions replay;
  replay.path = path;
  replay.pacing = ReplayPacing::kAsFastAsPossible;
  const std::unique_ptr<FrameSource> source = OpenReplay(replay);
  auto frames = std::make_shared<std::vector<cv::Mat>>();
  cv::Mat gray;
  FrameStamp stamp;
  for (;;) {
    const ReadStatus status = source->Read(&gray, &stamp);
    if (status == ReadStatus::kEndOfStream) break;
    if (status == ReadStatus::kFrame) frames->push_back(gray.clone());
  }
  if (frames->empty()) ThrowInputError(path, "no frame to cycle for the fake camera");
  return [frames](std::uint64_t index) { return (*frames)[index % frames->size()]; };
}

FrameGenerator MakePatternFrameGenerator(int width, int height) {
  if (width < 2 || height < 1 || width > 16384 || height > 16384) {
    throw InputError(fmt::format("fake pattern: bad size {}x{}", width, height));
  }
  constexpr int kFrames = 16, kStep = 3;
  // Smooth noise plus a few hard-edged boxes: texture for features, edges for alignment.
  cv::Mat base(height + kFrames * kStep, width + kFrames * kStep, CV_8UC1);
  cv::RNG rng(20240607);
  rng.fill(base, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(base, base, cv::Size(0, 0), 2.0);
  cv::normalize(base, base, 30, 220, cv::NORM_MINMAX);
  for (int i = 0; i < 12; ++i) {
    const cv::Point corner(rng.uniform(0, base.cols), rng.uniform(0, base.rows));
    const cv::Size size(rng.uniform(4, std::max(5, base.cols / 4)),
                        rng.uniform(4, std::max(5, base.rows / 4)));
    cv::rectangle(base, cv::Rect(corner, size), cv::Scalar(rng.uniform(0, 256)), cv::FILLED);
  }
  auto frames = std::make_shared<std::vector<cv::Mat>>();
  for (int k = 0; k < kFrames; ++k) {
    frames->push_back(base(cv::Rect(k * kStep, (k * kStep) / 2, width, height)).clone());
  }
  return [frames](std::uint64_t index) { return (*frames)[index % frames->size()]; };
}

namespace {

std::vector<std::string_view> Split(std::string_view text, char separator) {
  std::vector<std::string_view> parts;
  std::size_t start = 0;
  for (;;) {
    const std::size_t end = text.find(separator, start);
    parts.push_back(text.substr(start, end == std::string_view::npos ? end : end - start));
    if (end == std::string_view::npos) return parts;
    start = end + 1;
  }
}

}  // namespace

FakeV4l2Options ParseFakeV4l2DeviceString(const std::string& device) {
  constexpr std::string_view kPrefix = "fake:";
  constexpr const char* kKeys =
      "formats, sizes, max_fps, paced, padding, quality, buffers, unplug_at, unplug_ms, "
      "unplug_every, corrupt";
  if (!device.starts_with(kPrefix)) {
    throw InputError("device '" + device + "' is not a fake device (fake:...)");
  }
  const std::string_view rest = std::string_view(device).substr(kPrefix.size());
  const std::size_t question = rest.find('?');
  const std::string path(rest.substr(0, question));
  const auto fail = [&](std::string_view key, const std::string& what) -> void {
    throw InputError(fmt::format("device '{}': key '{}': {}", device, key, what));
  };
  const auto integer = [&](std::string_view key, std::string_view value, long min, long max) {
    long number = 0;
    if (!internal::ParseNumber(value, &number) || number < min || number > max) {
      fail(key, fmt::format("expected an integer in [{}, {}], got '{}'", min, max, value));
    }
    return number;
  };

  FakeV4l2Options options;
  std::vector<std::uint32_t> fourccs = {V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_MJPEG};
  std::vector<cv::Size> sizes;
  if (question != std::string_view::npos) {
    for (const std::string_view pair : Split(rest.substr(question + 1), '&')) {
      if (pair.empty()) continue;
      const std::size_t equals = pair.find('=');
      const std::string_view key = pair.substr(0, equals);
      if (equals == std::string_view::npos) fail(key, "has no value (expected key=value)");
      const std::string_view value = pair.substr(equals + 1);
      if (key == "formats") {
        fourccs.clear();
        for (const std::string_view name : Split(value, ',')) {
          if (name == "GREY") {
            fourccs.push_back(V4L2_PIX_FMT_GREY);
          } else if (name == "YUYV") {
            fourccs.push_back(V4L2_PIX_FMT_YUYV);
          } else if (name == "MJPEG" || name == "MJPG") {
            fourccs.push_back(V4L2_PIX_FMT_MJPEG);
          } else if (name == "RGB3") {
            fourccs.push_back(V4L2_PIX_FMT_RGB24);
          } else {
            fail(key, fmt::format("unknown format '{}' (known: GREY, YUYV, MJPEG, RGB3)", name));
          }
        }
      } else if (key == "sizes") {
        for (const std::string_view text : Split(value, ',')) {
          const std::size_t x = text.find('x');
          int w = 0, h = 0;
          if (x == std::string_view::npos || !internal::ParseNumber(text.substr(0, x), &w) ||
              !internal::ParseNumber(text.substr(x + 1), &h)) {
            fail(key, fmt::format("expected WxH[,WxH...], got '{}'", text));
          }
          sizes.emplace_back(w, h);
        }
      } else if (key == "max_fps") {
        if (!internal::ParseNumber(value, &options.max_fps)) {
          fail(key, fmt::format("expected a number, got '{}'", value));
        }
      } else if (key == "paced") {
        options.paced = integer(key, value, 0, 1) == 1;
      } else if (key == "padding") {
        options.row_padding = static_cast<int>(integer(key, value, 0, 4096));
      } else if (key == "quality") {
        options.jpeg_quality = static_cast<int>(integer(key, value, 1, 100));
      } else if (key == "buffers") {
        options.max_buffers = static_cast<int>(integer(key, value, 2, 32));
      } else if (key == "unplug_at") {
        options.unplug_at_frame = integer(key, value, 0, std::numeric_limits<long>::max());
      } else if (key == "unplug_ms") {
        options.unplug_ms = static_cast<int>(integer(key, value, 0, 3'600'000));
      } else if (key == "unplug_every") {
        options.unplug_every = integer(key, value, 1, std::numeric_limits<long>::max());
      } else if (key == "corrupt") {
        for (const std::string_view frame : Split(value, ',')) {
          options.corrupt_frames.push_back(
              static_cast<std::uint64_t>(integer(key, frame, 0, std::numeric_limits<long>::max())));
        }
      } else {
        fail(key, fmt::format("unknown key (known: {})", kKeys));
      }
    }
  }
  if (fourccs.empty()) fail("formats", "no format given");
  options.generator = path.empty()
                          ? MakePatternFrameGenerator(sizes.empty() ? 640 : sizes[0].width,
                                                      sizes.empty() ? 480 : sizes[0].height)
                          : MakeReplayFrameGenerator(path);
  if (sizes.empty()) sizes.push_back(options.generator(0).size());
  for (const std::uint32_t fourcc : fourccs) options.formats.push_back({fourcc, sizes});
  try {
    options.Check();
  } catch (const InputError& error) {
    throw InputError(fmt::format("device '{}': {}", device, error.what()));
  }
  return options;
}

}  // namespace sextant
