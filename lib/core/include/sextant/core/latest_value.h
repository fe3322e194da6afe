// The latest value of something one thread produces and another reads (the tracked pose, for
// the status report and tests), without locks: a triple buffer. The writer fills its own slot
// and publishes it with one atomic exchange; the reader takes the newest published slot with
// another. Neither waits for the other and no value is torn.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>

namespace sextant {

template <typename T>
class LatestValue {
 public:
  // Writer thread.
  void Publish(const T& value) {
    slots_[back_] = value;
    const std::uint8_t previous =
        middle_.exchange(static_cast<std::uint8_t>(back_ | kFresh), std::memory_order_acq_rel);
    back_ = previous & kIndex;
  }

  // Reader thread: copies the newest value into *value; false when nothing new was published
  // since the last call (then *value is left as it was).
  bool TakeNewest(T* value) {
    if ((middle_.load(std::memory_order_acquire) & kFresh) == 0) return false;
    const std::uint8_t previous = middle_.exchange(front_, std::memory_order_acq_rel);
    front_ = previous & kIndex;
    *value = slots_[front_];
    return true;
  }

 private:
  static constexpr std::uint8_t kIndex = 3;
  static constexpr std::uint8_t kFresh = 4;
  std::array<T, 3> slots_{};
  std::uint8_t back_ = 0;                // the writer's slot
  std::atomic<std::uint8_t> middle_{1};  // the handed-over slot, with the fresh flag
  std::uint8_t front_ = 2;               // the reader's slot
};

}  // namespace sextant
