// Runs independent per-item work on several threads, with an optional progress bar.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "sextant/core/event_count.h"

namespace sextant {

struct ParallelOptions {
  int num_threads = 0;        // 0: one per core
  std::string label;          // shown before the progress bar; empty: no bar
  bool show_progress = true;  // the bar is drawn only when stderr is a terminal
};

// Calls work(i) for i in [0, count) on up to num_threads threads. Items are taken in order
// from a shared counter, so long items do not stall the others. The first exception thrown
// by an item stops the hand-out of new items and is rethrown here after all threads join.
void ParallelFor(std::size_t count, const std::function<void(std::size_t)>& work,
                 const ParallelOptions& options = {});

// A fixed team of threads for work split inside one frame, on the hot path: the threads are
// made once, and a Run() neither allocates nor locks (futex hand-offs, a short spin first).
// Not for work that throws: a task must catch its own errors.
class ForkJoin {
 public:
  // `parts` - 1 helper threads; Run() does part 0 on the calling thread.
  explicit ForkJoin(int parts);
  ~ForkJoin();
  ForkJoin(const ForkJoin&) = delete;
  ForkJoin& operator=(const ForkJoin&) = delete;

  int parts() const { return static_cast<int>(helpers_.size()) + 1; }
  // Calls task(part) for every part in [0, parts()) concurrently; returns when all are done.
  template <typename Task>
  void Run(Task& task) {
    RunParts([](void* t, int part) { (*static_cast<Task*>(t))(part); }, &task);
  }

 private:
  using Thunk = void (*)(void*, int);
  void RunParts(Thunk thunk, void* task);
  void HelperLoop(int part, std::uint32_t seen);

  std::vector<std::thread> helpers_;
  Thunk thunk_ = nullptr;
  void* task_ = nullptr;
  EventCount start_;  // a Run() began (or the team is stopping)
  EventCount done_;   // a helper finished its part
  std::atomic<int> pending_{0};
  std::atomic<bool> stopping_{false};
};

}  // namespace sextant
