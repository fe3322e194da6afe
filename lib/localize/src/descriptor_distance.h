// The squared L2 distance between two descriptors of bytes: the inner loop of every matcher.
// Plain C++ that GCC vectorises at -O3 on x86 and ARM alike (the files that use it build at
// -O3).
#pragma once

#include <cstdint>

#include "sextant/features/features.h"

namespace sextant {

inline std::int32_t SquaredDistance(const std::uint8_t* a, const std::uint8_t* b) {
  std::int32_t d2 = 0;
  for (int k = 0; k < kDescriptorSize; ++k) {
    const std::int32_t diff = static_cast<std::int32_t>(a[k]) - b[k];
    d2 += diff * diff;
  }
  return d2;
}

}  // namespace sextant
