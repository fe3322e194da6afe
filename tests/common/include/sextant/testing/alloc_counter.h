// Counts calls of the global operator new in a test executable that links
// sextant_alloc_counter (which replaces operator new and delete). Used to prove that the
// per-frame path allocates nothing in steady state.
#pragma once

#include <cstdint>

namespace sextant::testing {

// Allocations by every thread since the program started.
std::uint64_t AllocationCount();
// Allocations by the calling thread since it started.
std::uint64_t ThreadAllocationCount();

// Counts the calling thread's allocations while it lives.
class ThreadAllocations {
 public:
  ThreadAllocations() : start_(ThreadAllocationCount()) {}
  std::uint64_t count() const { return ThreadAllocationCount() - start_; }

 private:
  std::uint64_t start_;
};

}  // namespace sextant::testing
