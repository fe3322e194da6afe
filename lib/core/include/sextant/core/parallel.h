// Runs independent per-item work on several threads, with an optional progress bar.
#pragma once

#include <cstddef>
#include <functional>
#include <string>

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

}  // namespace sextant
