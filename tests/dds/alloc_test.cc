// PublishPose allocates nothing once warm. This executable links the shared operator-new counter
// and counts the calls made on the thread that publishes, while it publishes (Fast DDS's own
// threads are not counted: they are not the per-frame path).
#include <gtest/gtest.h>

#include <fastrtps/xmlparser/XMLProfileManager.h>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <new>
#include <thread>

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

struct Measurement {
  std::uint64_t allocations = 0;
  int publishes = 0;
  int failed = 0;
};

// Publishes with `options` to `readers` (reliable or not) on each of the three pose topics,
// warms up until every reader has samples, then counts operator new during 300 PublishPose.
Measurement MeasurePublishPose(const PublisherOptions& options, std::vector<bool> readers) {
  NoIntraprocessDelivery();
  const auto publisher = Publisher::Create(options);
  std::vector<std::unique_ptr<testing::Inbox>> inboxes;
  std::vector<std::unique_ptr<Subscriber>> subscribers;
  for (TopicKind kind : {TopicKind::kPose, TopicKind::kPoseCov, TopicKind::kCameraPose}) {
    for (bool reliable : readers) {
      SubscriberOptions s;
      s.domain = options.domain;
      s.topic = TopicName(kind, options.camera);
      s.reliable = reliable;
      inboxes.push_back(std::make_unique<testing::Inbox>());
      subscribers.push_back(Subscriber::Create(s, inboxes.back()->PoseSink()));
    }
  }
  const auto all_received = [&] {
    for (const auto& inbox : inboxes) {
      if (inbox->pose_count() == 0) return false;
    }
    return true;
  };
  std::vector<PoseSample> samples;
  for (std::uint64_t frame = 0; frame < 400; ++frame) samples.push_back(testing::MakePose(frame));
  const auto end = std::chrono::steady_clock::now() + 5s;
  for (std::size_t k = 0; !all_received() || k < 20; ++k) {  // at least 20 warm-up writes
    if (std::chrono::steady_clock::now() > end) {
      ADD_FAILURE() << "not every reader got samples within 5 s";
      return {};
    }
    EXPECT_TRUE(publisher->PublishPose(samples[k % 100]));
    std::this_thread::sleep_for(3ms);
  }

  Measurement m;
  for (std::size_t k = 100; k < samples.size(); ++k) {
    {
      CountAllocations count;
      if (!publisher->PublishPose(samples[k])) ++m.failed;
      m.allocations += count.count();
    }
    ++m.publishes;
    std::this_thread::sleep_for(1ms);  // lets the readers acknowledge, as between frames
  }
  return m;
}

// Everything Sextant does per pose (conversion into the reused samples, serialization into the
// preallocated payloads, the UDP send) allocates nothing: with best-effort writers (Fast DDS's
// StatelessWriter) the count is exactly 0.
TEST(AllocationTest, PublishPoseAllocatesNothingWithBestEffortWriters) {
  PublisherOptions options;
  options.domain = 120;
  options.camera = "alloc_be";
  options.profiles = testing::LoopbackProfile();  // the shipped profile, with the option on top
  options.pose_reliability = PoseReliability::kBestEffort;
  const Measurement m = MeasurePublishPose(options, {false});
  std::cout << "[ measure  ] best-effort writers: " << m.allocations << " operator new calls in "
            << m.publishes << " PublishPose calls (3 writers, 1 best-effort reader each)\n";
  EXPECT_EQ(m.publishes, 300);
  EXPECT_EQ(m.failed, 0);
  EXPECT_EQ(m.allocations, 0u);
}

// The shipped RELIABLE writers: Fast DDS 2.9's StatefulWriter wraps lambdas in std::function
// on every write (unsent_change_added_to_history, check_acked_status via for_matched_readers),
// 10 heap allocations per write with matched readers, 5 without, whatever the memory policy
// (PREALLOCATED and DYNAMIC_REUSABLE measured alike; ASYNCHRONOUS publishing halves it on this
// thread). This pins that number so any further allocation (ours or a pool growing) fails.
TEST(AllocationTest, PublishPoseWithReliableWritersAllocatesOnlyInsideFastDds) {
  PublisherOptions options;  // built-in settings, the same as the shipped profile
  options.domain = 121;
  options.camera = "alloc_rel";
  const Measurement m = MeasurePublishPose(options, {true, false});
  std::cout << "[ measure  ] reliable writers: " << m.allocations << " operator new calls in "
            << m.publishes << " PublishPose calls (3 writers, 1 reliable + 1 best-effort reader "
            << "each)\n";
  EXPECT_EQ(m.publishes, 300);
  EXPECT_EQ(m.failed, 0);
  EXPECT_LE(m.allocations, 30u * static_cast<std::uint64_t>(m.publishes));
}

}  // namespace
}  // namespace sextant::dds
