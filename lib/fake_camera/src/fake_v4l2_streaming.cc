// The fake camera's buffer queue and frames: REQBUFS, QUERYBUF, QBUF, DQBUF, STREAMON and
// STREAMOFF, mmap, poll, and the frames produced at the negotiated rate (or on demand).
#include <linux/videodev2.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>

#include "fake_v4l2_buffer.h"
#include "frame_writer.h"
#include "sextant/core/clock.h"
#include "sextant/fake_camera/fake_v4l2_device.h"

namespace sextant {
namespace {

constexpr std::size_t kPage = 4096;

}  // namespace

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
  for (;;) {
    const std::int64_t due_ns = NextDueNs();
    if (due_ns > now_ns || SessionDead()) return;
    if (!produce_one(due_ns)) return;
  }
}

std::int64_t FakeV4l2Device::NextDueNs() const {
  return stream_start_ns_ +
         static_cast<std::int64_t>(std::llround(static_cast<double>(stream_frame_) * 1e9 / fps_));
}

void FakeV4l2Device::Fill(Buffer* buffer, std::uint64_t frame_number, std::int64_t timestamp_ns) {
  const bool corrupt = std::find(options_.corrupt_frames.begin(), options_.corrupt_frames.end(),
                                 frame_number) != options_.corrupt_frames.end();
  std::size_t bytesused =
      writer_->Write(options_.generator(frame_number), pixel_format_, cv::Size(width_, height_),
                     bytesperline_, buffer->memory.get(), buffer->length);
  if (corrupt && pixel_format_ == V4L2_PIX_FMT_MJPEG && bytesused > 64) {
    // A frame cut short with garbage in its middle, as a USB transfer error leaves it.
    bytesused /= 2;
    std::memset(buffer->memory.get() + bytesused / 2, 0xA5, 32);
  }
  buffer->bytesused = static_cast<std::uint32_t>(bytesused);
  buffer->flags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC | V4L2_BUF_FLAG_TSTAMP_SRC_SOE;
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
    const std::int64_t due_ns = NextDueNs();
    if (due_ns <= deadline_ns) {
      SleepUntilMonotonic(due_ns);
      Produce(std::max(due_ns, MonotonicNs()), false);
      if (SessionDead()) return ENODEV;
      *readable = stats_.done > 0;
      return 0;
    }
  }
  SleepUntilMonotonic(deadline_ns);  // nothing can arrive before the timeout
  return SessionDead() ? ENODEV : 0;
}

}  // namespace sextant
