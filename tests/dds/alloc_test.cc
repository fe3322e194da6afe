// PublishPose allocates nothing once warm with best-effort writers, and with reliable ones only
// what Fast DDS's write() does, counted exactly. This executable links the shared operator-new
// counter and counts the calls made on the thread that publishes, while it publishes (Fast DDS's
// own threads are not counted: they are not the per-frame path).
#include <gtest/gtest.h>

#include <fastrtps/xmlparser/XMLProfileManager.h>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <memory>
#include <new>
#include <string>
#include <thread>
#include <vector>

#include "dds_test_util.h"
#include "sextant/dds/publisher.h"
#include "sextant/dds/subscriber.h"
#include "sextant/dds/topics.h"
#include "sextant/testing/alloc_counter.h"

namespace {

// Counts operator new on this thread while alive.
using CountAllocations = sextant::testing::ThreadAllocations;

}  // namespace

namespace sextant::dds {
namespace {

using namespace std::chrono_literals;

TEST(AllocationTest, CounterSeesAllocationsOnThisThreadOnly) {
  CountAllocations count;
  auto* p = new std::uint64_t(7);
  std::thread([] { delete new int(1); }).join();  // another thread: not counted
  const std::uint64_t seen = count.count();
  delete p;
  EXPECT_GE(seen, 1u);
  EXPECT_LE(seen, 2u);  // the std::thread's state is allocated here too
}

// The daemon's readers live in other processes: Fast DDS's intraprocess delivery would run
// the readers' code (and this test's callbacks) on the publishing thread, so it is off here.
void NoIntraprocessDelivery() {
  eprosima::fastrtps::LibrarySettingsAttributes settings;
  settings.intraprocess_delivery = eprosima::fastrtps::INTRAPROCESS_OFF;
  eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings(settings);
}

// One camera's pose readers on the three pose topics, one per entry of `reliable`.
struct Readers {
  std::vector<std::unique_ptr<testing::Inbox>> inboxes;
  std::vector<std::unique_ptr<Subscriber>> subscribers;

  Readers(const PublisherOptions& options, const std::vector<bool>& reliable) {
    for (TopicKind kind : {TopicKind::kPose, TopicKind::kPoseCov, TopicKind::kCameraPose}) {
      for (bool r : reliable) {
        SubscriberOptions s;
        s.domain = options.domain;
        s.topic = TopicName(kind, options.camera);
        s.reliable = r;
        inboxes.push_back(std::make_unique<testing::Inbox>());
        subscribers.push_back(Subscriber::Create(s, inboxes.back()->PoseSink()));
      }
    }
  }
  bool AllReceived() const {
    for (const auto& inbox : inboxes) {
      if (inbox->pose_count() == 0) return false;
    }
    return true;
  }
};

struct Measurement {
  std::uint64_t allocations = 0;
  int publishes = 0;
  int failed = 0;
  int unexpected = 0;  // PublishPose calls whose count differs from the expected one
  std::string first_unexpected;
};

std::vector<PoseSample> Samples() {
  std::vector<PoseSample> samples;
  for (std::uint64_t frame = 0; frame < 400; ++frame) samples.push_back(testing::MakePose(frame));
  return samples;
}

// At least 20 warm-up writes, and until every reader has samples.
bool WarmUp(Publisher& publisher, const std::vector<PoseSample>& samples, const Readers* readers) {
  const auto end = std::chrono::steady_clock::now() + 5s;
  for (std::size_t k = 0; (readers != nullptr && !readers->AllReceived()) || k < 20; ++k) {
    if (std::chrono::steady_clock::now() > end) return false;
    EXPECT_TRUE(publisher.PublishPose(samples[k % 100]));
    std::this_thread::sleep_for(3ms);
  }
  return true;
}

// Counts operator new in each of 300 PublishPose calls and compares it with `expected`.
template <typename Expected>
Measurement CountPublishPose(Publisher& publisher, const std::vector<PoseSample>& samples,
                             Expected expected) {
  Measurement m;
  for (std::size_t k = 100; k < samples.size(); ++k) {
    std::uint64_t seen = 0;
    {
      CountAllocations count;
      if (!publisher.PublishPose(samples[k])) ++m.failed;
      seen = count.count();
    }
    m.allocations += seen;
    ++m.publishes;
    if (seen != expected(samples[k]) && m.unexpected++ == 0) {
      m.first_unexpected = "frame " + std::to_string(samples[k].frame) + ": " +
                           std::to_string(seen) + " instead of " +
                           std::to_string(expected(samples[k]));
    }
    std::this_thread::sleep_for(1ms);  // lets the readers acknowledge, as between frames
  }
  return m;
}

// Everything Sextant does per pose (conversion into the reused samples, serialization into the
// preallocated payloads, the UDP send) allocates nothing: with best-effort writers (Fast DDS's
// StatelessWriter) the count is exactly 0.
TEST(AllocationTest, PublishPoseAllocatesNothingWithBestEffortWriters) {
  NoIntraprocessDelivery();
  PublisherOptions options;
  options.domain = 120;
  options.camera = "alloc_be";
  options.profiles = testing::LoopbackProfile();  // the shipped profile, with the option on top
  options.pose_reliability = PoseReliability::kBestEffort;
  const auto publisher = Publisher::Create(options);
  const Readers readers(options, {false});
  const std::vector<PoseSample> samples = Samples();
  ASSERT_TRUE(WarmUp(*publisher, samples, &readers)) << "not every reader got samples in 5 s";
  const Measurement m = CountPublishPose(*publisher, samples, [](const PoseSample&) { return 0u; });
  std::cout << "[ measure  ] best-effort writers: " << m.allocations << " operator new calls in "
            << m.publishes << " PublishPose calls (3 writers, 1 best-effort reader each)\n";
  EXPECT_EQ(m.publishes, 300);
  EXPECT_EQ(m.failed, 0);
  EXPECT_EQ(m.allocations, 0u);
}

// The shipped RELIABLE writers (Fast DDS 2.9.1's StatefulWriter) allocate in every write(),
// on the publishing thread, whatever the QoS. Each of these two builds a
// std::function<bool(ReaderProxy*)> from a lambda and passes it by value through the
// for_matched_readers overloads (3 reader lists -> 2 -> 1), so the lambda is copied 4 times:
//  - check_acked_status(), on every write: its lambda holds 3 references (24 bytes);
//  - unsent_change_added_to_history(), with any reader matched, reliable or not: `this` and 3
//    references (32 bytes).
// libstdc++ keeps a callable inside the std::function only up to 16 bytes, so each of the 5
// constructions is one operator new: 5 per write without readers, 10 with. Measured with call
// stacks, and the same under every lever tried: PREALLOCATED, PREALLOCATED_WITH_REALLOC and
// DYNAMIC_REUSABLE history (DYNAMIC_RESERVE adds a CacheChange_t and a payload per write),
// larger resource limits, fixed matched_subscriber_allocation and participant allocation
// limits, disable_positive_acks, heartbeat period and piggyback, max_blocking_time, data
// sharing, VOLATILE, no deadline. ASYNCHRONOUS publishing moves check_acked_status to the flow
// controller's thread (5 per write stay here), for about +0.1 ms median and twice the mean and
// p99 write-to-reader latency on loopback. Each ACKNACK costs 10 more on the receive thread.
// A later Fast DDS takes the lambda as a template parameter: this test then fails, and the
// reliable writers may be free of allocation.
constexpr std::uint64_t kPerWriteAlways = 5;       // check_acked_status
constexpr std::uint64_t kPerWriteWithReaders = 5;  // unsent_change_added_to_history

// Per PublishPose: rt/<camera>/pose, pose_cov, camera_pose (readers matched here) and rt/tf
// (none); a lost frame writes camera_pose only.
std::uint64_t ExpectedReliable(const PoseSample& sample, bool readers) {
  const std::uint64_t matched = kPerWriteAlways + (readers ? kPerWriteWithReaders : 0);
  if (sample.state == TrackingState::kLost) return matched;
  return 3 * matched + kPerWriteAlways;
}

TEST(AllocationTest, PublishPoseWithReliableWritersAllocatesOnlyInsideFastDds) {
  NoIntraprocessDelivery();
  PublisherOptions options;  // built-in settings, the same as the shipped profile
  options.domain = 121;
  options.camera = "alloc_rel";
  const auto publisher = Publisher::Create(options);
  const std::vector<PoseSample> samples = Samples();

  ASSERT_TRUE(WarmUp(*publisher, samples, nullptr));
  const Measurement alone = CountPublishPose(
      *publisher, samples, [](const PoseSample& s) { return ExpectedReliable(s, false); });
  std::cout << "[ measure  ] reliable writers: " << alone.allocations << " operator new calls in "
            << alone.publishes << " PublishPose calls (4 writers, no reader)\n";
  EXPECT_EQ(alone.publishes, 300);
  EXPECT_EQ(alone.failed, 0);
  EXPECT_EQ(alone.unexpected, 0) << alone.first_unexpected;

  const Readers readers(options, {true, false});
  ASSERT_TRUE(WarmUp(*publisher, samples, &readers)) << "not every reader got samples in 5 s";
  const Measurement m = CountPublishPose(
      *publisher, samples, [](const PoseSample& s) { return ExpectedReliable(s, true); });
  std::cout << "[ measure  ] reliable writers: " << m.allocations << " operator new calls in "
            << m.publishes << " PublishPose calls (3 writers with 1 reliable + 1 best-effort "
            << "reader each, rt/tf with none)\n";
  EXPECT_EQ(m.publishes, 300);
  EXPECT_EQ(m.failed, 0);
  EXPECT_EQ(m.unexpected, 0) << m.first_unexpected;
}

}  // namespace
}  // namespace sextant::dds
