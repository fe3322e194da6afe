#include "sextant/capture/v4l2.h"

#include <fmt/format.h>
#include <linux/videodev2.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <vector>

#include "capture_internal.h"
#include "sextant/core/error.h"
#include "sextant/image/gray_decoder.h"

namespace sextant {
namespace {

using internal::MonotonicNs;
using internal::SourceStatus;

constexpr int kPollTimeoutMs = 100;
constexpr int kMaxBuffers = 32;
constexpr std::int64_t kSkipLogIntervalNs = 1'000'000'000;

std::string FourccName(std::uint32_t fourcc) {
  std::string name;
  for (int shift = 0; shift < 32; shift += 8) {
    const char c = static_cast<char>((fourcc >> shift) & 0xFF);
    name += std::isprint(static_cast<unsigned char>(c)) ? c : '?';
  }
  while (!name.empty() && name.back() == ' ') name.pop_back();
  return name;
}

std::string ErrnoText(int error) { return std::strerror(error); }

class V4l2Source final : public FrameSource {
 public:
  V4l2Source(const V4l2Options& options, std::unique_ptr<V4l2Device> device)
      : options_(options), device_(std::move(device)) {
    mappings_.reserve(kMaxBuffers);
  }
  ~V4l2Source() override { Teardown(); }
  V4l2Source(const V4l2Source&) = delete;
  V4l2Source& operator=(const V4l2Source&) = delete;

  // Opens and starts streaming; throws InputError naming the device.
  void Start() {
    const int error = device_->Open(options_.device);
    if (error != 0) {
      throw InputError(
          fmt::format("V4L2 device {}: cannot open: {}", options_.device, ErrnoText(error)));
    }
    opened_ = true;
    const std::string problem = Setup();
    if (!problem.empty()) {
      Teardown();
      throw InputError(fmt::format("V4L2 device {}: {}", options_.device, problem));
    }
    status_.set_state(SourceState::kStreaming);
    spdlog::info("capture: {}", description_);
  }

  ReadStatus Read(cv::Mat* gray, FrameStamp* stamp) override {
    if (status_.state() == SourceState::kReopening) return Reopen();
    if (pending_loss_ != 0) return Lose(std::exchange(pending_loss_, 0), "VIDIOC_QBUF");
    bool readable = false;
    int error = device_->Poll(kPollTimeoutMs, &readable);
    if (error != 0) return Lose(error, "poll");
    if (!readable) return ReadStatus::kNoFrame;
    v4l2_buffer buffer{};
    buffer.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    buffer.memory = V4L2_MEMORY_MMAP;
    error = device_->Ioctl(VIDIOC_DQBUF, &buffer);
    if (error == EAGAIN || error == EINTR) return ReadStatus::kNoFrame;
    if (error != 0) return Lose(error, "VIDIOC_DQBUF");
    if (buffer.index >= mappings_.size()) return Lose(EINVAL, "VIDIOC_DQBUF (buffer index)");
    const ReadStatus status = Convert(buffer, gray, stamp);
    // Every dequeued buffer goes back, frame or not. A failure shows on the next call, so
    // this frame is still delivered.
    error = device_->Ioctl(VIDIOC_QBUF, &buffer);
    if (error != 0) pending_loss_ = error;
    return status;
  }

  int width() const override { return options_.width; }
  int height() const override { return options_.height; }
  double nominal_fps() const override { return nominal_fps_; }
  std::string Describe() const override { return status_.description(); }
  SourceCounters counters() const override { return status_.Snapshot(); }
  SourceState state() const override { return status_.state(); }
  std::string last_error() const override { return status_.error(); }

 private:
  struct Mapping {
    void* address = nullptr;
    std::size_t length = 0;
  };

  // Capabilities, format, rate, buffers, streaming. An empty string on success, else what
  // failed (start-up and reopening only: it allocates).
  std::string Setup() {
    v4l2_capability capability{};
    int error = device_->Ioctl(VIDIOC_QUERYCAP, &capability);
    if (error != 0) {
      return "VIDIOC_QUERYCAP failed (not a V4L2 device?): " + ErrnoText(error);
    }
    const std::uint32_t caps = (capability.capabilities & V4L2_CAP_DEVICE_CAPS) != 0
                                   ? capability.device_caps
                                   : capability.capabilities;
    if ((caps & V4L2_CAP_VIDEO_CAPTURE) == 0) {
      return fmt::format("not a video capture device (capabilities 0x{:08x})", caps);
    }
    if ((caps & V4L2_CAP_STREAMING) == 0) return "does not support streaming (mmap) I/O";

    std::string problem = NegotiateFormat();
    if (!problem.empty()) return problem;
    SetFrameRate();

    v4l2_requestbuffers request{};
    request.count = static_cast<std::uint32_t>(options_.buffers);
    request.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    request.memory = V4L2_MEMORY_MMAP;
    error = device_->Ioctl(VIDIOC_REQBUFS, &request);
    if (error != 0) return "VIDIOC_REQBUFS failed: " + ErrnoText(error);
    requested_buffers_ = true;
    if (request.count < 2 || request.count > kMaxBuffers) {
      return fmt::format("the driver gave {} mmap buffers (need 2 to {})", request.count,
                         kMaxBuffers);
    }
    for (std::uint32_t i = 0; i < request.count; ++i) {
      v4l2_buffer buffer{};
      buffer.index = i;
      buffer.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      buffer.memory = V4L2_MEMORY_MMAP;
      error = device_->Ioctl(VIDIOC_QUERYBUF, &buffer);
      if (error != 0) return fmt::format("VIDIOC_QUERYBUF {} failed: {}", i, ErrnoText(error));
      Mapping mapping;
      mapping.length = buffer.length;
      error = device_->Mmap(buffer.length, buffer.m.offset, &mapping.address);
      if (error != 0) return fmt::format("mmap of buffer {} failed: {}", i, ErrnoText(error));
      mappings_.push_back(mapping);
    }
    for (std::uint32_t i = 0; i < request.count; ++i) {
      v4l2_buffer buffer{};
      buffer.index = i;
      buffer.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      buffer.memory = V4L2_MEMORY_MMAP;
      error = device_->Ioctl(VIDIOC_QBUF, &buffer);
      if (error != 0) return fmt::format("VIDIOC_QBUF {} failed: {}", i, ErrnoText(error));
    }
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    error = device_->Ioctl(VIDIOC_STREAMON, &type);
    if (error != 0) return "VIDIOC_STREAMON failed: " + ErrnoText(error);
    streaming_ = true;
    description_ = fmt::format("v4l2 {} {}x{} {} {:g} fps", options_.device, options_.width,
                               options_.height, FourccName(pixel_format_), nominal_fps_);
    status_.SetDescription(description_);
    return {};
  }

  std::string NegotiateFormat() {
    std::vector<std::uint32_t> offered;
    for (std::uint32_t index = 0; index < 256; ++index) {
      v4l2_fmtdesc description{};
      description.index = index;
      description.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      if (device_->Ioctl(VIDIOC_ENUM_FMT, &description) != 0) break;
      offered.push_back(description.pixelformat);
    }
    std::string offered_text;
    for (const std::uint32_t fourcc : offered) {
      offered_text += (offered_text.empty() ? "" : ", ") + FourccName(fourcc);
    }
    if (offered_text.empty()) offered_text = "nothing";
    const auto is_offered = [&](std::uint32_t fourcc) {
      return std::find(offered.begin(), offered.end(), fourcc) != offered.end();
    };
    std::vector<std::uint32_t> candidates;
    const auto add = [&](V4l2PixelFormat format) {
      if (options_.format != V4l2PixelFormat::kAuto && options_.format != format) return;
      if (format == V4l2PixelFormat::kGrey && is_offered(V4L2_PIX_FMT_GREY)) {
        candidates.push_back(V4L2_PIX_FMT_GREY);
      } else if (format == V4l2PixelFormat::kYuyv && is_offered(V4L2_PIX_FMT_YUYV)) {
        candidates.push_back(V4L2_PIX_FMT_YUYV);
      } else if (format == V4l2PixelFormat::kMjpeg) {
        if (is_offered(V4L2_PIX_FMT_MJPEG)) candidates.push_back(V4L2_PIX_FMT_MJPEG);
        if (is_offered(V4L2_PIX_FMT_JPEG)) candidates.push_back(V4L2_PIX_FMT_JPEG);
      }
    };
    add(V4l2PixelFormat::kGrey);  // preference order: no conversion, cheap, then decoding
    add(V4l2PixelFormat::kYuyv);
    add(V4l2PixelFormat::kMjpeg);
    if (candidates.empty()) {
      if (options_.format == V4l2PixelFormat::kAuto) {
        return "offers none of the formats Sextant reads (GREY, YUYV, MJPEG); it offers " +
               offered_text;
      }
      return fmt::format("does not offer the format {}; it offers {}",
                         V4l2PixelFormatName(options_.format), offered_text);
    }
    std::string tried;
    for (const std::uint32_t fourcc : candidates) {
      v4l2_format format{};
      format.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      format.fmt.pix.width = static_cast<std::uint32_t>(options_.width);
      format.fmt.pix.height = static_cast<std::uint32_t>(options_.height);
      format.fmt.pix.pixelformat = fourcc;
      format.fmt.pix.field = V4L2_FIELD_ANY;
      const int error = device_->Ioctl(VIDIOC_S_FMT, &format);
      std::string outcome;
      if (error != 0) {
        outcome = "VIDIOC_S_FMT failed: " + ErrnoText(error);
      } else if (format.fmt.pix.pixelformat != fourcc) {
        outcome = "the driver chose " + FourccName(format.fmt.pix.pixelformat) + " instead";
      } else if (static_cast<int>(format.fmt.pix.width) != options_.width ||
                 static_cast<int>(format.fmt.pix.height) != options_.height) {
        outcome = fmt::format("the driver adjusted the requested {}x{} to {}x{}", options_.width,
                              options_.height, format.fmt.pix.width, format.fmt.pix.height);
      } else {
        pixel_format_ = fourcc;
        const std::size_t min_line =
            static_cast<std::size_t>(options_.width) * (fourcc == V4L2_PIX_FMT_YUYV ? 2 : 1);
        bytesperline_ = std::max<std::size_t>(format.fmt.pix.bytesperline, min_line);
        return {};
      }
      tried += (tried.empty() ? "" : "; ") + FourccName(fourcc) + ": " + outcome;
    }
    return fmt::format("no offered format gives {}x{} ({})", options_.width, options_.height,
                       tried);
  }

  void SetFrameRate() {
    v4l2_streamparm parameters{};
    parameters.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    v4l2_fract& period = parameters.parm.capture.timeperframe;
    if (std::abs(options_.fps - std::round(options_.fps)) < 1e-9) {
      period = {1, static_cast<std::uint32_t>(std::lround(options_.fps))};
    } else {
      period = {1000, static_cast<std::uint32_t>(std::lround(options_.fps * 1000))};
    }
    int error = device_->Ioctl(VIDIOC_S_PARM, &parameters);
    if (error != 0) error = device_->Ioctl(VIDIOC_G_PARM, &parameters);
    if (error == 0 && (parameters.parm.capture.capability & V4L2_CAP_TIMEPERFRAME) != 0 &&
        period.numerator > 0 && period.denominator > 0) {
      nominal_fps_ = static_cast<double>(period.denominator) / period.numerator;
      if (std::abs(nominal_fps_ - options_.fps) > 0.01 * options_.fps) {
        spdlog::warn("v4l2 {}: the driver runs at {:g} fps instead of the requested {:g}",
                     options_.device, nominal_fps_, options_.fps);
      }
    } else {
      nominal_fps_ = 0;
      spdlog::warn("v4l2 {}: cannot set or read the frame rate ({}); it is unknown",
                   options_.device, error != 0 ? ErrnoText(error) : "no V4L2_CAP_TIMEPERFRAME");
    }
  }

  // Stops streaming and releases buffers and the device; errors are ignored (the device may be
  // gone already).
  void Teardown() {
    if (streaming_) {
      int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      device_->Ioctl(VIDIOC_STREAMOFF, &type);
      streaming_ = false;
    }
    for (const Mapping& mapping : mappings_) device_->Munmap(mapping.address, mapping.length);
    mappings_.clear();
    if (requested_buffers_) {
      v4l2_requestbuffers request{};
      request.count = 0;
      request.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      request.memory = V4L2_MEMORY_MMAP;
      device_->Ioctl(VIDIOC_REQBUFS, &request);
      requested_buffers_ = false;
    }
    if (opened_) {
      device_->Close();
      opened_ = false;
    }
  }

  ReadStatus Convert(const v4l2_buffer& buffer, cv::Mat* gray, FrameStamp* stamp) {
    const Mapping& mapping = mappings_[buffer.index];
    const auto* data = static_cast<const std::uint8_t*>(mapping.address);
    const std::size_t used = std::min<std::size_t>(buffer.bytesused, mapping.length);
    const std::uint64_t sequence = sequence_base_ + buffer.sequence;
    if ((buffer.flags & V4L2_BUF_FLAG_ERROR) != 0) {
      return Skip(status_.skipped_corrupt, sequence, "the driver flagged it damaged");
    }
    if (used == 0) return Skip(status_.skipped_corrupt, sequence, "zero bytes");
    const int width = options_.width, height = options_.height;
    if (pixel_format_ == V4L2_PIX_FMT_GREY || pixel_format_ == V4L2_PIX_FMT_YUYV) {
      const std::size_t pixel_bytes = pixel_format_ == V4L2_PIX_FMT_YUYV ? 2 : 1;
      const std::size_t needed = bytesperline_ * static_cast<std::size_t>(height - 1) +
                                 pixel_bytes * static_cast<std::size_t>(width);
      if (used < needed) return Skip(status_.skipped_size, sequence, "fewer bytes than a frame");
      internal::EnsureGray(width, height, gray);
      if (pixel_format_ == V4L2_PIX_FMT_GREY) {
        internal::GreyFromGrey(data, bytesperline_, gray);
      } else {
        internal::GreyFromYuyv(data, bytesperline_, gray);
      }
    } else {
      const char* why = "";
      cv::Size size;
      switch (jpeg_.DecodeJpeg(data, used, width, height, gray, &why, &size)) {
        case DecodeStatus::kOk:
          break;
        case DecodeStatus::kSize:
          return Skip(status_.skipped_size, sequence, "MJPEG frame of another size");
        default:  // fails on warnings too: a truncated frame decodes partly, with a warning
          return Skip(status_.skipped_corrupt, sequence, why);
      }
    }
    std::int64_t monotonic_ns = 0;
    if ((buffer.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC &&
        (buffer.timestamp.tv_sec != 0 || buffer.timestamp.tv_usec != 0)) {
      monotonic_ns = static_cast<std::int64_t>(buffer.timestamp.tv_sec) * 1'000'000'000 +
                     static_cast<std::int64_t>(buffer.timestamp.tv_usec) * 1000;
    } else {
      monotonic_ns = MonotonicNs();  // the driver's clock is unknown: the dequeue time
    }
    stamp->sequence = sequence;
    stamp->capture_monotonic_ns = monotonic_ns;
    stamp->capture_realtime_ns = internal::RealtimeFromMonotonic(monotonic_ns);
    stamp->source_time_s = static_cast<double>(monotonic_ns) * 1e-9;
    last_sequence_ = sequence;
    delivered_any_ = true;
    SourceStatus::Bump(status_.frames);
    return ReadStatus::kFrame;
  }

  // Counts a skipped frame; logs at most once a second (a bad cable damages every frame).
  ReadStatus Skip(std::atomic<std::uint64_t>& counter, std::uint64_t sequence, const char* why) {
    SourceStatus::Bump(counter);
    ++skips_since_log_;
    const std::int64_t now_ns = MonotonicNs();
    if (last_skip_log_ns_ == 0 || now_ns - last_skip_log_ns_ >= kSkipLogIntervalNs) {
      std::string message =
          fmt::format("v4l2 {}: skipped frame {}: {}", options_.device, sequence, why);
      if (skips_since_log_ > 1) {
        message += fmt::format(" ({} frames skipped since the last message)", skips_since_log_);
      }
      spdlog::warn("{}", message);
      status_.SetError(std::move(message));
      last_skip_log_ns_ = now_ns;
      skips_since_log_ = 0;
    }
    return ReadStatus::kSkipped;
  }

  ReadStatus Lose(int error, const char* call) {
    Teardown();
    status_.set_state(SourceState::kReopening);
    SourceStatus::Bump(status_.device_lost);
    backoff_ms_ = options_.reopen_min_ms;
    next_attempt_ns_ = MonotonicNs() + std::int64_t{backoff_ms_} * 1'000'000;
    failed_attempts_ = 0;
    std::string message =
        fmt::format("v4l2 {}: {} failed: {}; reopening", options_.device, call, ErrnoText(error));
    spdlog::error("{}", message);
    status_.SetError(std::move(message));
    return ReadStatus::kDeviceLost;
  }

  ReadStatus Reopen() {
    std::int64_t now_ns = MonotonicNs();
    if (now_ns < next_attempt_ns_) {
      internal::SleepUntilMonotonic(std::min(next_attempt_ns_, now_ns + internal::kMaxWaitNs));
      now_ns = MonotonicNs();
      if (now_ns < next_attempt_ns_) return ReadStatus::kNoFrame;
    }
    SourceStatus::Bump(status_.reopen_attempts);
    std::string problem;
    const int error = device_->Open(options_.device);
    if (error != 0) {
      problem = "cannot open: " + ErrnoText(error);
    } else {
      opened_ = true;
      problem = Setup();
    }
    if (problem.empty()) {
      sequence_base_ = delivered_any_ ? last_sequence_ + 1 : 0;
      status_.set_state(SourceState::kStreaming);
      SourceStatus::Bump(status_.reopens);
      spdlog::info("v4l2 {}: reopened after {} failed attempts: {}", options_.device,
                   failed_attempts_, description_);
      return ReadStatus::kNoFrame;
    }
    Teardown();
    ++failed_attempts_;
    backoff_ms_ = std::min(backoff_ms_ * 2, options_.reopen_max_ms);
    next_attempt_ns_ = MonotonicNs() + std::int64_t{backoff_ms_} * 1'000'000;
    std::string message = fmt::format("v4l2 {}: reopen attempt {} failed: {}; next in {} ms",
                                      options_.device, failed_attempts_, problem, backoff_ms_);
    spdlog::warn("{}", message);
    status_.SetError(std::move(message));
    return ReadStatus::kNoFrame;
  }

  const V4l2Options options_;
  std::unique_ptr<V4l2Device> device_;
  GrayDecoder jpeg_;  // made once, reused for every MJPEG frame
  std::vector<Mapping> mappings_;
  bool opened_ = false, requested_buffers_ = false, streaming_ = false;
  std::uint32_t pixel_format_ = 0;
  std::size_t bytesperline_ = 0;
  double nominal_fps_ = 0;
  std::string description_;
  int pending_loss_ = 0;  // a QBUF error, reported on the next Read

  // V4L2 restarts its sequence at STREAMON; after a reopen ours continues past the last frame.
  std::uint64_t sequence_base_ = 0, last_sequence_ = 0;
  bool delivered_any_ = false;

  int backoff_ms_ = 0;
  int failed_attempts_ = 0;
  std::int64_t next_attempt_ns_ = 0;
  std::int64_t last_skip_log_ns_ = 0;
  std::uint64_t skips_since_log_ = 0;
  SourceStatus status_;
};

}  // namespace

const char* V4l2PixelFormatName(V4l2PixelFormat format) {
  switch (format) {
    case V4l2PixelFormat::kAuto:
      return "auto";
    case V4l2PixelFormat::kGrey:
      return "GREY";
    case V4l2PixelFormat::kYuyv:
      return "YUYV";
    case V4l2PixelFormat::kMjpeg:
      return "MJPEG";
  }
  return "?";
}

bool ParseV4l2PixelFormat(const std::string& text, V4l2PixelFormat* format) {
  std::string upper = text;
  std::transform(upper.begin(), upper.end(), upper.begin(),
                 [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
  for (const V4l2PixelFormat candidate : {V4l2PixelFormat::kAuto, V4l2PixelFormat::kGrey,
                                          V4l2PixelFormat::kYuyv, V4l2PixelFormat::kMjpeg}) {
    std::string name = V4l2PixelFormatName(candidate);
    std::transform(name.begin(), name.end(), name.begin(),
                   [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
    if (upper == name) {
      *format = candidate;
      return true;
    }
  }
  return false;
}

void V4l2Options::Check() const {
  if (device.empty()) throw InputError("device is empty");
  if (width < 1 || height < 1 || width > 16384 || height > 16384) {
    throw InputError(
        fmt::format("width and height must be in [1, 16384], got {}x{}", width, height));
  }
  if (!(std::isfinite(fps) && fps > 0 && fps <= 1000)) {
    throw InputError(fmt::format("fps must be in (0, 1000], got {}", fps));
  }
  if (buffers < 2 || buffers > kMaxBuffers) {
    throw InputError(fmt::format("buffers must be in [2, {}], got {}", kMaxBuffers, buffers));
  }
  if (reopen_min_ms < 1 || reopen_min_ms > 600'000) {
    throw InputError(fmt::format("reopen_min_ms must be in [1, 600000], got {}", reopen_min_ms));
  }
  if (reopen_max_ms < reopen_min_ms || reopen_max_ms > 600'000) {
    throw InputError(fmt::format("reopen_max_ms must be in [reopen_min_ms ({}), 600000], got {}",
                                 reopen_min_ms, reopen_max_ms));
  }
}

std::unique_ptr<FrameSource> OpenV4l2(const V4l2Options& options,
                                      std::unique_ptr<V4l2Device> device) {
  options.Check();
  if (device == nullptr) throw InputError("v4l2: no device given");
  auto source = std::make_unique<V4l2Source>(options, std::move(device));
  source->Start();
  return source;
}

std::unique_ptr<FrameSource> OpenV4l2(const V4l2Options& options) {
  return OpenV4l2(options, CreateSystemV4l2Device());
}

}  // namespace sextant
