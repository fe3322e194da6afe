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
#include "participant.h"  // lib/dds/src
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

TEST(QosLogTest, IncompatibleReadersAreLoggedWithTopicAndPolicy) {
  auto sink = std::make_shared<spdlog::sinks::ringbuffer_sink_mt>(64);
  const auto previous = spdlog::default_logger();
  spdlog::set_default_logger(std::make_shared<spdlog::logger>("qos_test", sink));

  const int domain = 107;
  PublisherOptions options;
  options.domain = domain;
  options.camera = "qos";
  const auto publisher = Publisher::Create(options);

  // Raw Fast DDS readers on rt/qos/pose: one TRANSIENT_LOCAL, one with a 50 ms deadline.
  fdds::DomainParticipant* participant =
      internal::CreateParticipant(domain, internal::ParticipantQos(domain, {}, false, "qos_test"));
  fdds::TypeSupport type(new geometry_msgs::msg::dds_::PoseStamped_PubSubType());
  type.register_type(participant);
  fdds::Topic* topic =
      participant->create_topic("rt/qos/pose", type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  fdds::Subscriber* subscriber = participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  fdds::DataReaderQos durable = internal::PoseReaderQos(true, 1);
  durable.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
  ASSERT_NE(subscriber->create_datareader(topic, durable), nullptr);
  fdds::DataReaderQos strict = internal::PoseReaderQos(false, 1);
  strict.deadline().period = eprosima::fastrtps::Duration_t(0, 50'000'000);
  ASSERT_NE(subscriber->create_datareader(topic, strict), nullptr);

  EXPECT_TRUE(testing::WaitFor(
      [&] {
        return LogHas(sink, "'rt/qos/pose'") && LogHas(sink, "policy 2 (DURABILITY)") &&
               LogHas(sink, "policy 4 (DEADLINE)");
      },
      5s));
  EXPECT_EQ(publisher->matched_pose_readers(), 0);
  internal::DeleteParticipant(participant);
  spdlog::set_default_logger(previous);
  for (const std::string& line : sink->last_formatted()) std::cout << "  logged: " << line;
}

// With dds.pose_reliability: best_effort, a ROS 2 default (reliable) subscriber cannot match:
// the log says so, naming the policy, so a user sees why `ros2 topic echo` shows nothing.
TEST(QosLogTest, AReliableReaderOfBestEffortPosesIsLogged) {
  auto sink = std::make_shared<spdlog::sinks::ringbuffer_sink_mt>(64);
  const auto previous = spdlog::default_logger();
  spdlog::set_default_logger(std::make_shared<spdlog::logger>("qos_test", sink));

  const int domain = 113;
  PublisherOptions options;
  options.domain = domain;
  options.camera = "qos_be";
  options.pose_reliability = PoseReliability::kBestEffort;
  const auto publisher = Publisher::Create(options);

  fdds::DomainParticipant* participant =
      internal::CreateParticipant(domain, internal::ParticipantQos(domain, {}, false, "qos_test"));
  fdds::TypeSupport type(new geometry_msgs::msg::dds_::PoseStamped_PubSubType());
  type.register_type(participant);
  fdds::Topic* topic =
      participant->create_topic("rt/qos_be/pose", type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  fdds::Subscriber* subscriber = participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  ASSERT_NE(subscriber->create_datareader(topic, internal::PoseReaderQos(true, 1)), nullptr);

  EXPECT_TRUE(testing::WaitFor(
      [&] { return LogHas(sink, "'rt/qos_be/pose'") && LogHas(sink, "(RELIABILITY)"); }, 5s));
  EXPECT_EQ(publisher->matched_pose_readers(), 0);
  internal::DeleteParticipant(participant);
  spdlog::set_default_logger(previous);
  for (const std::string& line : sink->last_formatted()) std::cout << "  logged: " << line;
}

}  // namespace
}  // namespace sextant::dds
