// A futex-backed event counter: a consumer reads the count, checks its condition, and waits
// for the count to move; a producer changes the state, then signals. No mutex, so an idle
// thread sleeps instead of spinning. Not std::atomic::wait: libstdc++ 12 spins with sched_yield
// before it sleeps, and on a loaded core each yield can hand the CPU to another process for a
// whole time slice, which made frame hand-offs take milliseconds under load.
#pragma once

#include <linux/futex.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <climits>
#include <cstdint>
#include <ctime>

namespace sextant {

class EventCount {
 public:
  // The count to pass to Wait(): read it before checking the condition, so that a signal
  // between the check and the wait is not missed.
  std::uint32_t Events() const { return events_.load(std::memory_order_acquire); }

  // Blocks until a Signal() after `seen`.
  void Wait(std::uint32_t seen) const {
    // A short spin catches a hand-off from the other core without a system call.
    for (int i = 0; i < kSpins; ++i) {
      if (events_.load(std::memory_order_acquire) != seen) return;
      CpuRelax();
    }
    // Dekker with Signal(): the waiter count is raised before the event count is re-read, and
    // Signal() bumps the event count before it reads the waiter count (both sequentially
    // consistent), so either the waiter sees the event or Signal() sees the waiter. The futex
    // itself re-checks the value in the kernel.
    waiters_.fetch_add(1, std::memory_order_seq_cst);
    while (events_.load(std::memory_order_seq_cst) == seen) {
      syscall(SYS_futex, EventWord(), FUTEX_WAIT_PRIVATE, seen, nullptr, nullptr, 0);
    }
    waiters_.fetch_sub(1, std::memory_order_release);
  }

  // The same, for at most `timeout_ns`; false when it passed without a signal.
  bool WaitFor(std::uint32_t seen, std::int64_t timeout_ns) const {
    if (events_.load(std::memory_order_acquire) != seen) return true;
    if (timeout_ns <= 0) return false;
    waiters_.fetch_add(1, std::memory_order_seq_cst);
    // One futex wait with the whole timeout: a spurious wake-up returns early, which a caller
    // that re-checks its deadline (the rig's loop) absorbs.
    const timespec relative{static_cast<time_t>(timeout_ns / 1'000'000'000),
                            static_cast<long>(timeout_ns % 1'000'000'000)};
    if (events_.load(std::memory_order_seq_cst) == seen) {
      syscall(SYS_futex, EventWord(), FUTEX_WAIT_PRIVATE, seen, &relative, nullptr, 0);
    }
    waiters_.fetch_sub(1, std::memory_order_release);
    return events_.load(std::memory_order_acquire) != seen;
  }

  // Wakes every waiter.
  void Signal() {
    events_.fetch_add(1, std::memory_order_seq_cst);
    if (waiters_.load(std::memory_order_seq_cst) != 0) {
      syscall(SYS_futex, EventWord(), FUTEX_WAKE_PRIVATE, INT_MAX, nullptr, nullptr, 0);
    }
  }

 private:
  std::uint32_t* EventWord() const {
    static_assert(sizeof(std::atomic<std::uint32_t>) == sizeof(std::uint32_t) &&
                  std::atomic<std::uint32_t>::is_always_lock_free);
    return reinterpret_cast<std::uint32_t*>(&events_);
  }
  static void CpuRelax() {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#elif defined(__aarch64__) || defined(__arm__)
    asm volatile("yield");
#endif
  }

  static constexpr int kSpins = 256;

  alignas(64) mutable std::atomic<std::uint32_t> events_{0};
  mutable std::atomic<std::uint32_t> waiters_{0};
};

}  // namespace sextant
