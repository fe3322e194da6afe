// A bounded single-producer single-consumer ring of small trivially copyable items (frame
// pointers), lock-free, with the two policies the pipeline needs when it is full:
//   - PushEvictOldest: real time, the newest item wins; the producer takes back the oldest
//     (a compare-and-swap on the head, the only index both sides write).
//   - TryPush: lossless back-pressure; the producer waits and retries.
// Waiting is an EventCount (a futex), bumped by every push and pop.
#pragma once

#include <atomic>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <type_traits>

#include "sextant/core/event_count.h"

namespace sextant {

template <typename T>
class SpscRing {
  static_assert(std::is_trivially_copyable_v<T>, "the ring copies items with plain loads");

 public:
  // `capacity` is rounded up to a power of two.
  explicit SpscRing(std::size_t capacity)
      : capacity_(std::bit_ceil(capacity < 1 ? std::size_t{1} : capacity)),
        mask_(capacity_ - 1),
        slots_(std::make_unique<std::atomic<T>[]>(capacity_)) {}
  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  std::size_t capacity() const { return capacity_; }
  std::size_t size() const {
    return static_cast<std::size_t>(tail_.load(std::memory_order_acquire) -
                                    head_.load(std::memory_order_acquire));
  }

  // Producer. False when full.
  bool TryPush(T item) {
    const std::uint64_t tail = tail_.load(std::memory_order_relaxed);
    if (tail - head_.load(std::memory_order_acquire) >= capacity_) return false;
    slots_[tail & mask_].store(item, std::memory_order_relaxed);
    tail_.store(tail + 1, std::memory_order_release);
    Signal();
    return true;
  }

  // Producer. When full, removes the oldest item into *evicted and returns true; the new item is
  // always queued.
  bool PushEvictOldest(T item, T* evicted) {
    bool did_evict = false;
    while (!TryPush(item)) {
      if (TryPopImpl(evicted)) {
        did_evict = true;
      }
    }
    return did_evict;
  }

  // Consumer. False when empty.
  bool TryPop(T* item) { return TryPopImpl(item); }

  // Consumer: the event count to pass to Wait() (read it before TryPop so that a push between
  // the failed pop and the wait is not missed).
  std::uint32_t Events() const { return events_.Events(); }
  // Blocks until an event after `seen` (a push, a pop, or Wake()).
  void Wait(std::uint32_t seen) const { events_.Wait(seen); }
  // Wakes every waiter (shutdown).
  void Wake() { Signal(); }

 private:
  bool TryPopImpl(T* item) {
    std::uint64_t head = head_.load(std::memory_order_acquire);
    while (true) {
      if (head == tail_.load(std::memory_order_acquire)) return false;
      // Read before claiming: the producer writes slot `head` only after head has moved past it,
      // so the value read is the item at `head` whichever side wins the claim.
      const T value = slots_[head & mask_].load(std::memory_order_relaxed);
      if (head_.compare_exchange_weak(head, head + 1, std::memory_order_acq_rel,
                                      std::memory_order_acquire)) {
        *item = value;
        Signal();
        return true;
      }
    }
  }
  void Signal() { events_.Signal(); }

  const std::size_t capacity_;
  const std::size_t mask_;
  std::unique_ptr<std::atomic<T>[]> slots_;
  alignas(64) std::atomic<std::uint64_t> head_{0};
  alignas(64) std::atomic<std::uint64_t> tail_{0};
  EventCount events_;
};

}  // namespace sextant
