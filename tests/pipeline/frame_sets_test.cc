#include "sextant/pipeline/frame_sets.h"

#include <gtest/gtest.h>

#include "sextant/core/error.h"

namespace sextant {
namespace {

constexpr std::int64_t kMs = 1'000'000;

FrameSetOptions Rig(int cameras) {
  FrameSetOptions o;
  o.cameras = cameras;
  o.window_ns = 5 * kMs;
  o.max_wait_ns = 50 * kMs;
  return o;
}

// Adds a frame and expects it queued; slots are numbered by the caller.
void Queue(FrameSetAssembler* a, int camera, std::int64_t stamp_ms, std::uint32_t slot,
           std::int64_t now_ms) {
  std::uint32_t evicted = 0;
  EXPECT_EQ(a->Add(camera, stamp_ms * kMs, slot, now_ms * kMs, &evicted),
            FrameSetAssembler::Added::kQueued);
}

TEST(FrameSetsTest, SynchronisedCamerasMakeCompleteSetsInOrder) {
  FrameSetAssembler a(Rig(3));
  FrameSet set;
  for (int f = 0; f < 5; ++f) {
    const std::int64_t t = 33 * f;
    Queue(&a, 0, t, 10 * f + 0, t + 20);
    EXPECT_FALSE(a.Take((t + 20) * kMs, &set)) << "two cameras still to come";
    Queue(&a, 2, t + 1, 10 * f + 2, t + 21);  // within the window
    EXPECT_FALSE(a.Take((t + 21) * kMs, &set));
    Queue(&a, 1, t + 3, 10 * f + 1, t + 22);
    ASSERT_TRUE(a.Take((t + 22) * kMs, &set));
    EXPECT_EQ(set.stamp_ns, t * kMs);
    EXPECT_EQ(set.frames, 3);
    EXPECT_FALSE(set.timed_out);
    for (std::uint32_t c = 0; c < 3; ++c) EXPECT_EQ(set.slots[c], 10u * f + c);
    EXPECT_FALSE(a.Take((t + 22) * kMs, &set));
  }
  EXPECT_EQ(a.counters().sets, 5u);
  EXPECT_EQ(a.counters().complete, 5u);
}

// A camera beyond the window is in no set of the others: each frame is solved at its own time,
// with the cameras within the window of it, and never with frames of another instant.
TEST(FrameSetsTest, ACameraOutOfSyncBeyondTheWindowIsSolvedApart) {
  FrameSetAssembler a(Rig(2));
  FrameSet set;
  Queue(&a, 0, 0, 1, 10);
  Queue(&a, 1, 20, 2, 30);  // 20 ms late: beyond the 5 ms window
  ASSERT_TRUE(a.Take(30 * kMs, &set));
  EXPECT_EQ(set.stamp_ns, 0);
  EXPECT_EQ(set.frames, 1);
  EXPECT_EQ(set.slots[0], 1u);
  EXPECT_EQ(set.slots[1], FrameSet::kNoFrame);
  EXPECT_FALSE(set.timed_out) << "camera 1 showed it has no frame at 0 ms";
  EXPECT_FALSE(a.Take(30 * kMs, &set)) << "camera 1's frame waits for camera 0's next";
  Queue(&a, 0, 33, 3, 43);
  ASSERT_TRUE(a.Take(43 * kMs, &set));
  EXPECT_EQ(set.stamp_ns, 20 * kMs);
  EXPECT_EQ(set.slots[1], 2u);
  EXPECT_EQ(set.slots[0], FrameSet::kNoFrame);
  EXPECT_EQ(a.counters().missing[0], 1u);
  EXPECT_EQ(a.counters().missing[1], 1u);
  EXPECT_EQ(a.counters().complete, 0u);
}

// A camera that stops (unplugged, covered by a stall): its sets go out after max_wait with
// the others, and a frame that then comes for a set already solved is refused as late.
TEST(FrameSetsTest, AMissingCameraTimesOutAndItsLateFrameIsRefused) {
  FrameSetAssembler a(Rig(2));
  FrameSet set;
  Queue(&a, 0, 0, 1, 10);
  EXPECT_FALSE(a.Take(59 * kMs, &set)) << "49 ms after the first frame: still waiting";
  ASSERT_TRUE(a.Take(60 * kMs, &set));
  EXPECT_TRUE(set.timed_out);
  EXPECT_EQ(set.frames, 1);
  EXPECT_EQ(set.slots[1], FrameSet::kNoFrame);
  std::uint32_t evicted = 0;
  EXPECT_EQ(a.Add(1, 2 * kMs, 7, 61 * kMs, &evicted), FrameSetAssembler::Added::kLate);
  EXPECT_EQ(a.counters().late[1], 1u);
  // An older frame than the last set is late too; a newer one opens the next set.
  EXPECT_EQ(a.Add(0, -10 * kMs, 8, 61 * kMs, &evicted), FrameSetAssembler::Added::kLate);
  Queue(&a, 1, 34, 9, 62);
  Queue(&a, 0, 33, 10, 62);
  ASSERT_TRUE(a.Take(62 * kMs, &set));
  EXPECT_EQ(set.frames, 2);
  EXPECT_EQ(set.stamp_ns, 33 * kMs);
}

TEST(FrameSetsTest, ACameraRunningAheadGivesUpItsOldestFrame) {
  FrameSetOptions o = Rig(2);
  o.queue = 2;
  FrameSetAssembler a(o);
  std::uint32_t evicted = 99;
  Queue(&a, 0, 0, 1, 0);
  Queue(&a, 0, 33, 2, 33);
  EXPECT_EQ(a.Add(0, 66 * kMs, 3, 66 * kMs, &evicted), FrameSetAssembler::Added::kEvicted);
  EXPECT_EQ(evicted, 1u);
  EXPECT_EQ(a.counters().evicted[0], 1u);
  FrameSet set;
  ASSERT_TRUE(a.Flush(&set));
  EXPECT_EQ(set.slots[0], 2u);
  ASSERT_TRUE(a.Flush(&set));
  EXPECT_EQ(set.slots[0], 3u);
  EXPECT_FALSE(a.Flush(&set));
}

TEST(FrameSetsTest, OptionsAreChecked) {
  FrameSetOptions o = Rig(static_cast<int>(kMaxRigCameras) + 1);
  EXPECT_THROW(o.Check(), InputError);
  o = Rig(2);
  o.window_ns = -1;
  EXPECT_THROW(o.Check(), InputError);
  o = Rig(2);
  o.queue = 0;
  EXPECT_THROW(o.Check(), InputError);
}

}  // namespace
}  // namespace sextant
