#include "sextant/pipeline/frame.h"

namespace sextant {

FramePool::FramePool(std::size_t count, int width, int height, std::size_t max_keypoints)
    : busy_(std::make_unique<std::atomic<bool>[]>(count)) {
  frames_.reserve(count);
  for (std::size_t i = 0; i < count; ++i) {
    auto frame = std::make_unique<Frame>();
    frame->gray.create(height, width, CV_8UC1);
    frame->features.keypoints.reserve(max_keypoints);
    frame->features.descriptors.reserve(max_keypoints * kDescriptorSize);
    frames_.push_back(std::move(frame));
    busy_[i].store(false, std::memory_order_relaxed);
  }
}

Frame* FramePool::Acquire() {
  for (std::size_t i = 0; i < frames_.size(); ++i) {
    bool expected = false;
    if (!busy_[i].load(std::memory_order_relaxed) &&
        busy_[i].compare_exchange_strong(expected, true, std::memory_order_acquire)) {
      return frames_[i].get();
    }
  }
  return nullptr;
}

void FramePool::Release(Frame* frame) {
  for (std::size_t i = 0; i < frames_.size(); ++i) {
    if (frames_[i].get() == frame) {
      busy_[i].store(false, std::memory_order_release);
      return;
    }
  }
}

std::size_t FramePool::in_use() const {
  std::size_t n = 0;
  for (std::size_t i = 0; i < frames_.size(); ++i) n += busy_[i].load(std::memory_order_relaxed);
  return n;
}

}  // namespace sextant
