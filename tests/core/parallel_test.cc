#include "sextant/core/parallel.h"

#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>
#include <vector>

namespace sextant {
namespace {

TEST(ParallelForTest, VisitsEveryItemOnce) {
  std::vector<std::atomic<int>> visits(1000);
  ParallelFor(visits.size(), [&](std::size_t i) { visits[i]++; },
              {.num_threads = 2, .label = "", .show_progress = false});
  for (const auto& v : visits) EXPECT_EQ(v.load(), 1);
}

TEST(ParallelForTest, RethrowsTheFirstError) {
  EXPECT_THROW(ParallelFor(100,
                           [](std::size_t i) {
                             if (i == 17) throw std::invalid_argument("item 17");
                           },
                           {.num_threads = 2, .label = "", .show_progress = false}),
               std::invalid_argument);
}

TEST(ParallelForTest, ZeroItemsIsFine) {
  ParallelFor(0, [](std::size_t) { FAIL(); });
}

}  // namespace
}  // namespace sextant
