// A reader that asks more than the pose writers offer gets no data, and the publisher logs why
// (topic and policy) through spdlog.
#include <gtest/gtest.h>
#include <spdlog/sinks/ringbuffer_sink.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include "dds_test_util.h"
#include "qos.h"  // lib/dds/src
#include "sextant/dds/publisher.h"
#include "sextantPubSubTypes.h"

namespace sextant::dds {
namespace {

using namespace std::chrono_literals;
namespace fdds = eprosima::fastdds::dds;

bool LogHas(const std::shared_ptr<spdlog::sinks::ringbuffer_sink_mt>& sink,
            const std::string& text) {
  for (const std::string& line : sink->last_formatted()) {
    if (line.find(text) != std::string::npos) return true;
  }
  return false;
}

// Sextant's pose writers of `options` (their log kept in a ring buffer), and a raw Fast DDS
// participant to make readers of rt/<camera>/pose with any QoS.
class QosLogTest : public ::testing::Test {
 protected:
  void Start(const PublisherOptions& options) {
    previous_ = spdlog::default_logger();
    spdlog::set_default_logger(std::make_shared<spdlog::logger>("qos_test", sink_));
    publisher_ = Publisher::Create(options);
    participant_ = internal::CreateParticipant(
        options.domain, internal::ParticipantQos(options.domain, {}, false, "qos_test"));
    type_.register_type(participant_);
    topic_ = participant_->create_topic("rt/" + options.camera + "/pose", type_.get_type_name(),
                                        fdds::TOPIC_QOS_DEFAULT);
    subscriber_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  }
  void TearDown() override {
    if (participant_ != nullptr) internal::DeleteParticipant(participant_);
    if (previous_ != nullptr) spdlog::set_default_logger(previous_);
    for (const std::string& line : sink_->last_formatted()) std::cout << "  logged: " << line;
  }
  bool Logged(const std::string& text) const { return LogHas(sink_, text); }

  std::shared_ptr<spdlog::sinks::ringbuffer_sink_mt> sink_ =
      std::make_shared<spdlog::sinks::ringbuffer_sink_mt>(64);
  std::shared_ptr<spdlog::logger> previous_;
  std::unique_ptr<Publisher> publisher_;
  fdds::DomainParticipant* participant_ = nullptr;
  fdds::TypeSupport type_{new geometry_msgs::msg::dds_::PoseStamped_PubSubType()};
  fdds::Topic* topic_ = nullptr;
  fdds::Subscriber* subscriber_ = nullptr;
};

TEST_F(QosLogTest, IncompatibleReadersAreLoggedWithTopicAndPolicy) {
  PublisherOptions options;
  options.domain = 107;
  options.camera = "qos";
  Start(options);
  // One TRANSIENT_LOCAL reader, one with a 50 ms deadline.
  fdds::DataReaderQos durable = internal::PoseReaderQos(true, 1);
  durable.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
  ASSERT_NE(subscriber_->create_datareader(topic_, durable), nullptr);
  fdds::DataReaderQos strict = internal::PoseReaderQos(false, 1);
  strict.deadline().period = eprosima::fastrtps::Duration_t(0, 50'000'000);
  ASSERT_NE(subscriber_->create_datareader(topic_, strict), nullptr);

  EXPECT_TRUE(testing::WaitFor(
      [&] {
        return Logged("'rt/qos/pose'") && Logged("policy 2 (DURABILITY)") &&
               Logged("policy 4 (DEADLINE)");
      },
      5s));
  EXPECT_EQ(publisher_->matched_pose_readers(), 0);
}

// With dds.pose_reliability: best_effort, a ROS 2 default (reliable) subscriber cannot match:
// the log says so, naming the policy, so a user sees why `ros2 topic echo` shows nothing.
TEST_F(QosLogTest, AReliableReaderOfBestEffortPosesIsLogged) {
  PublisherOptions options;
  options.domain = 113;
  options.camera = "qos_be";
  options.pose_reliability = PoseReliability::kBestEffort;
  Start(options);
  ASSERT_NE(subscriber_->create_datareader(topic_, internal::PoseReaderQos(true, 1)), nullptr);

  EXPECT_TRUE(
      testing::WaitFor([&] { return Logged("'rt/qos_be/pose'") && Logged("(RELIABILITY)"); }, 5s));
  EXPECT_EQ(publisher_->matched_pose_readers(), 0);
}

}  // namespace
}  // namespace sextant::dds
