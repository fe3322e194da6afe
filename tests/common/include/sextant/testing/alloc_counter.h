// Counts calls of the global operator new and delete in a test executable that links
// sextant_alloc_counter (which replaces them). Used to prove that the per-frame path allocates
// and frees nothing in steady state.
#pragma once

#include <cstdint>

namespace sextant::testing {

// Allocations by every thread since the program started.
std::uint64_t AllocationCount();
// Allocations by the calling thread since it started.
std::uint64_t ThreadAllocationCount();
// Frees (operator delete of a non-null pointer) by the calling thread since it started.
std::uint64_t ThreadFreeCount();

// Counts the calling thread's allocations while it lives.
class ThreadAllocations {
 public:
  ThreadAllocations() : start_(ThreadAllocationCount()) {}
  std::uint64_t count() const { return ThreadAllocationCount() - start_; }

 private:
  std::uint64_t start_;
};

}  // namespace sextant::testing
