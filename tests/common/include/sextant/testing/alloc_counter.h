// Counts calls of the global operator new in a test executable that links
// sextant_alloc_counter (which replaces operator new and delete). Used to prove that the
// per-frame path allocates nothing in steady state.
#pragma once

#include <cstdint>

namespace sextant::testing {

// Allocations by every thread since the program started.
std::uint64_t AllocationCount();

}  // namespace sextant::testing
