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

namespace sextant {
namespace {

// Each Run() calls every part exactly once and returns only after all of them, from the first
// Run() after construction (before the helpers are scheduled) to thousands in a row.
TEST(ForkJoinTest, EveryRunCallsEveryPartOnceAndWaitsForAll) {
  for (int parts : {1, 2, 3}) {
    ForkJoin team(parts);
    EXPECT_EQ(team.parts(), parts);
    std::vector<std::atomic<int>> calls(static_cast<std::size_t>(parts));
    for (int run = 1; run <= 2000; ++run) {
      auto task = [&](int part) { calls[static_cast<std::size_t>(part)].fetch_add(1); };
      team.Run(task);
      for (int p = 0; p < parts; ++p) {
        ASSERT_EQ(calls[static_cast<std::size_t>(p)].load(), run) << parts << " parts, part " << p;
      }
    }
  }
}

}  // namespace
}  // namespace sextant
