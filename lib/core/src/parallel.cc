#include "sextant/core/parallel.h"

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

#include "sextant/core/progress.h"

namespace sextant {

void ParallelFor(std::size_t count, const std::function<void(std::size_t)>& work,
                 const ParallelOptions& options) {
  int threads = options.num_threads > 0 ? options.num_threads
                                        : static_cast<int>(std::thread::hardware_concurrency());
  threads = std::clamp(threads, 1, static_cast<int>(std::max<std::size_t>(count, 1)));
  ProgressBar progress(options.label, count, options.show_progress && !options.label.empty());

  std::atomic<std::size_t> next{0};
  std::atomic<bool> failed{false};
  std::exception_ptr first_error;
  std::mutex error_mutex;
  auto run = [&] {
    while (!failed.load(std::memory_order_relaxed)) {
      const std::size_t i = next.fetch_add(1);
      if (i >= count) return;
      try {
        work(i);
      } catch (...) {
        std::lock_guard lock(error_mutex);
        if (!first_error) first_error = std::current_exception();
        failed = true;
        return;
      }
      progress.Advance();
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(run);
  run();
  for (std::thread& thread : pool) thread.join();
  if (first_error) std::rethrow_exception(first_error);
  progress.Finish();
}

ForkJoin::ForkJoin(int parts) {
  // Read here, not in the helper: a Run() may signal before a new thread gets to its loop.
  const std::uint32_t seen = start_.Events();
  for (int part = 1; part < std::max(parts, 1); ++part) {
    helpers_.emplace_back([this, part, seen] { HelperLoop(part, seen); });
  }
}

ForkJoin::~ForkJoin() {
  stopping_.store(true, std::memory_order_release);
  start_.Signal();
  for (std::thread& helper : helpers_) helper.join();
}

void ForkJoin::RunParts(Thunk thunk, void* task) {
  if (helpers_.empty()) {
    thunk(task, 0);
    return;
  }
  thunk_ = thunk;
  task_ = task;
  pending_.store(static_cast<int>(helpers_.size()), std::memory_order_release);
  start_.Signal();  // publishes the task (sequentially consistent)
  thunk(task, 0);
  while (true) {
    const std::uint32_t seen = done_.Events();
    if (pending_.load(std::memory_order_acquire) == 0) return;
    done_.Wait(seen);
  }
}

void ForkJoin::HelperLoop(int part, std::uint32_t seen) {
  while (true) {
    start_.Wait(seen);
    seen = start_.Events();
    if (stopping_.load(std::memory_order_acquire)) return;
    thunk_(task_, part);
    pending_.fetch_sub(1, std::memory_order_acq_rel);
    done_.Signal();
  }
}

}  // namespace sextant
