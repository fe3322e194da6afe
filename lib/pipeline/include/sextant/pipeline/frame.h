// A frame on its way through the pipeline, and the pool all frames come from. Every buffer a
// frame needs (image, keypoints, descriptors) is allocated when the pool is made, so that the
// per-frame path only reuses memory.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <vector>

#include "sextant/capture/frame_source.h"
#include "sextant/core/clock.h"  // MonotonicNs: the clock of every stage time
#include "sextant/features/features.h"
#include "sextant/localize/localizer.h"

namespace sextant {

// When each stage started and finished with the frame (CLOCK_MONOTONIC ns; 0 = not reached).
struct StageTimes {
  std::int64_t extract_start_ns = 0, extract_end_ns = 0;
  std::int64_t locate_start_ns = 0, locate_end_ns = 0;
  std::int64_t publish_ns = 0;
};

struct Frame {
  std::uint64_t number = 0;  // admission order into the pipeline, from 0
  FrameStamp stamp;          // from the source: sequence, capture instant, source time
  cv::Mat gray;
  Features features;
  LocalizationResult result;
  StageTimes times;
  bool extraction_failed = false;
};

// A fixed set of frames; Acquire and Release are lock-free and may be called from any thread.
class FramePool {
 public:
  // `max_keypoints`: the feature buffers' reserved capacity (more keypoints still work, but the
  // first frame that has them allocates).
  FramePool(std::size_t count, int width, int height, std::size_t max_keypoints);
  FramePool(const FramePool&) = delete;
  FramePool& operator=(const FramePool&) = delete;

  Frame* Acquire();  // nullptr when every frame is in use
  void Release(Frame* frame);
  std::size_t size() const { return frames_.size(); }
  std::size_t in_use() const;

 private:
  std::vector<std::unique_ptr<Frame>> frames_;
  std::unique_ptr<std::atomic<bool>[]> busy_;
};

}  // namespace sextant
