#include <gtest/gtest.h>

#include <cstdint>
#include <thread>
#include <vector>

#include "sextant/core/latest_value.h"
#include "sextant/pipeline/spsc_ring.h"

namespace sextant {
namespace {

TEST(SpscRing, RoundsCapacityAndKeepsOrder) {
  SpscRing<int> ring(3);
  EXPECT_EQ(ring.capacity(), 4u);
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(ring.TryPush(i));
  EXPECT_FALSE(ring.TryPush(4));
  int value = -1;
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(ring.TryPop(&value));
    EXPECT_EQ(value, i);
  }
  EXPECT_FALSE(ring.TryPop(&value));
}

TEST(SpscRing, EvictsTheOldestWhenFull) {
  SpscRing<int> ring(2);
  int evicted = -1;
  EXPECT_FALSE(ring.PushEvictOldest(0, &evicted));
  EXPECT_FALSE(ring.PushEvictOldest(1, &evicted));
  EXPECT_TRUE(ring.PushEvictOldest(2, &evicted));
  EXPECT_EQ(evicted, 0);
  int value = -1;
  ASSERT_TRUE(ring.TryPop(&value));
  EXPECT_EQ(value, 1);
  ASSERT_TRUE(ring.TryPop(&value));
  EXPECT_EQ(value, 2);
}

// Lossless: every item arrives once, in order, while both sides run flat out.
TEST(SpscRing, LosslessUnderContention) {
  constexpr std::uint64_t kItems = 2'000'000;
  SpscRing<std::uint64_t> ring(8);
  std::thread producer([&] {
    for (std::uint64_t i = 1; i <= kItems; ++i) {
      while (true) {
        const std::uint32_t seen = ring.Events();
        if (ring.TryPush(i)) break;
        ring.Wait(seen);
      }
    }
  });
  std::uint64_t expected = 1;
  while (expected <= kItems) {
    const std::uint32_t seen = ring.Events();
    std::uint64_t value = 0;
    if (!ring.TryPop(&value)) {
      ring.Wait(seen);
      continue;
    }
    ASSERT_EQ(value, expected);
    ++expected;
  }
  producer.join();
}

// Newest wins: the consumer sees an increasing subsequence, and every item is either consumed
// or evicted by the producer, exactly once.
TEST(SpscRing, EvictionUnderContentionAccountsForEveryItem) {
  constexpr std::uint64_t kItems = 1'000'000;
  SpscRing<std::uint64_t> ring(4);
  std::uint64_t evicted_count = 0, evicted_sum = 0;
  std::atomic<bool> done{false};
  std::thread producer([&] {
    for (std::uint64_t i = 1; i <= kItems; ++i) {
      std::uint64_t evicted = 0;
      if (ring.PushEvictOldest(i, &evicted)) {
        ++evicted_count;
        evicted_sum += evicted;
      }
    }
    done.store(true);
    ring.Wake();
  });
  std::uint64_t consumed = 0, consumed_sum = 0, last = 0;
  while (true) {
    const std::uint32_t seen = ring.Events();
    std::uint64_t value = 0;
    if (ring.TryPop(&value)) {
      ASSERT_GT(value, last);
      last = value;
      ++consumed;
      consumed_sum += value;
      // A slow consumer now and then, so that the ring fills and evicts.
      if (value % 64 == 0) std::this_thread::yield();
      continue;
    }
    if (done.load()) {
      if (ring.TryPop(&value)) {
        ASSERT_GT(value, last);
        last = value;
        ++consumed;
        consumed_sum += value;
        continue;
      }
      break;
    }
    ring.Wait(seen);
  }
  producer.join();
  EXPECT_EQ(consumed + evicted_count, kItems);
  EXPECT_EQ(consumed_sum + evicted_sum, kItems * (kItems + 1) / 2);
  EXPECT_EQ(last, kItems);  // the newest item is never lost
}

struct Sample {
  std::uint64_t a = 0, b = 0, c = 0;
};

TEST(LatestValue, NeverTornAndNeverOlder) {
  LatestValue<Sample> latest;
  Sample value;
  EXPECT_FALSE(latest.TakeNewest(&value));
  constexpr std::uint64_t kWrites = 500'000;
  std::thread writer([&] {
    for (std::uint64_t i = 1; i <= kWrites; ++i) latest.Publish({i, 2 * i, 3 * i});
  });
  std::uint64_t last = 0, reads = 0;
  while (last < kWrites) {
    if (!latest.TakeNewest(&value)) continue;
    ASSERT_EQ(value.b, 2 * value.a);
    ASSERT_EQ(value.c, 3 * value.a);
    ASSERT_GT(value.a, last);
    last = value.a;
    ++reads;
  }
  writer.join();
  EXPECT_GT(reads, 0u);
}

}  // namespace
}  // namespace sextant
