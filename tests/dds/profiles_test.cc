// The shipped loopback profile and the settings built in code are the same (the docs promise
// it), and the writers get the QoS the contract needs.
#include <gtest/gtest.h>

#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastrtps/attributes/ParticipantAttributes.h>
#include <fastrtps/attributes/PublisherAttributes.h>
#include <fastrtps/utils/IPLocator.h>
#include <fastrtps/xmlparser/XMLParser.h>
#include <fastrtps/xmlparser/XMLProfileManager.h>
#include <fastrtps/xmlparser/XMLTree.h>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <map>

#include "dds_test_util.h"
#include "qos.h"  // lib/dds/src

namespace sextant::dds {
namespace {

namespace fdds = eprosima::fastdds::dds;
namespace xml = eprosima::fastrtps::xmlparser;

void ExpectLoopbackOnly(const fdds::DomainParticipantQos& qos) {
  EXPECT_EQ(qos.wire_protocol().builtin.discovery_config.leaseDuration_announcementperiod,
            internal::kAnnouncementPeriod);
  EXPECT_FALSE(qos.transport().use_builtin_transports);
  ASSERT_EQ(qos.transport().user_transports.size(), 1u);
  const auto* udp = dynamic_cast<const eprosima::fastdds::rtps::UDPv4TransportDescriptor*>(
      qos.transport().user_transports[0].get());
  ASSERT_NE(udp, nullptr) << "not a UDPv4 transport";
  EXPECT_EQ(udp->interfaceWhiteList, std::vector<std::string>{"127.0.0.1"});
  std::vector<std::string> peers;
  for (const auto& locator : qos.wire_protocol().builtin.initialPeersList) {
    peers.push_back(eprosima::fastrtps::rtps::IPLocator::ip_to_string(locator) + ":" +
                    std::to_string(locator.port));
  }
  // Domain 108's discovery multicast port, 7400 + 250 * 108; port 0 on the unicast peer lets
  // Fast DDS probe the first participant indices' ports.
  EXPECT_EQ(peers, (std::vector<std::string>{"239.255.0.1:34400", "127.0.0.1:0"}));
}

TEST(ProfilesTest, ShippedLoopbackProfileEqualsTheBuiltInSettings) {
  const auto profile = testing::LoopbackProfile();
  const fdds::DomainParticipantQos from_file = internal::ParticipantQos(108, profile, false, "t");
  const fdds::DomainParticipantQos built_in = internal::ParticipantQos(108, {}, false, "t");
  ExpectLoopbackOnly(from_file);
  ExpectLoopbackOnly(built_in);

  // Writer QoS needs a Publisher to read profiles through: one participant, no traffic needed.
  fdds::DomainParticipant* participant = internal::CreateParticipant(108, built_in);
  fdds::Publisher* publisher = participant->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  ASSERT_NE(publisher, nullptr);
  for (int deadline_ms : {0, 200, 1500}) {
    SCOPED_TRACE(deadline_ms);
    const fdds::DataWriterQos pose_file =
        internal::PoseWriterQos(publisher, profile, deadline_ms, PoseReliability::kProfile);
    const fdds::DataWriterQos pose_code =
        internal::PoseWriterQos(publisher, {}, deadline_ms, PoseReliability::kProfile);
    EXPECT_TRUE(pose_file == pose_code);
    EXPECT_EQ(pose_code.reliability().kind, fdds::RELIABLE_RELIABILITY_QOS);
    EXPECT_EQ(pose_code.durability().kind, fdds::VOLATILE_DURABILITY_QOS);
    EXPECT_EQ(pose_code.history().kind, fdds::KEEP_LAST_HISTORY_QOS);
    EXPECT_EQ(pose_code.history().depth, 1);
    EXPECT_EQ(pose_file.endpoint().history_memory_policy,
              eprosima::fastrtps::rtps::PREALLOCATED_MEMORY_MODE);
    EXPECT_EQ(pose_file.data_sharing().kind(), fdds::OFF);
    EXPECT_EQ(pose_file.resource_limits().max_samples, 1);
    if (deadline_ms == 0) {
      EXPECT_EQ(pose_file.deadline().period, eprosima::fastrtps::c_TimeInfinite);
    } else {
      EXPECT_EQ(pose_file.deadline().period.to_ns(), deadline_ms * 1'000'000LL);
    }
  }
  // The reliability option wins over the file, as the deadline does; kProfile leaves it.
  for (const auto& source : {profile, std::filesystem::path()}) {
    SCOPED_TRACE(source);
    EXPECT_EQ(internal::PoseWriterQos(publisher, source, 200, PoseReliability::kBestEffort)
                  .reliability()
                  .kind,
              fdds::BEST_EFFORT_RELIABILITY_QOS);
    EXPECT_EQ(internal::PoseWriterQos(publisher, source, 200, PoseReliability::kReliable)
                  .reliability()
                  .kind,
              fdds::RELIABLE_RELIABILITY_QOS);
  }
  const fdds::DataWriterQos status_file = internal::StatusWriterQos(publisher, profile);
  const fdds::DataWriterQos status_code = internal::StatusWriterQos(publisher, {});
  EXPECT_TRUE(status_file == status_code);
  EXPECT_EQ(status_code.durability().kind, fdds::TRANSIENT_LOCAL_DURABILITY_QOS);
  EXPECT_EQ(status_code.reliability().kind, fdds::RELIABLE_RELIABILITY_QOS);
  EXPECT_EQ(status_code.history().depth, 1);
  internal::DeleteParticipant(participant);
}

// Profile name -> node of a profiles file, parsed by Fast DDS's parser without registering
// anything (the LAN file's names would clash with the loopback file's in the factory).
std::map<std::string, xml::BaseNode*> ProfileNodes(const std::filesystem::path& path,
                                                   xml::up_base_node_t* root) {
  std::map<std::string, xml::BaseNode*> nodes;
  if (xml::XMLParser::loadXML(path.string(), *root) != xml::XMLP_ret::XML_OK) {
    ADD_FAILURE() << path << ": Fast DDS's parser rejects it";
    return nodes;
  }
  std::vector<xml::BaseNode*> todo{root->get()};
  while (!todo.empty()) {
    xml::BaseNode* node = todo.back();
    todo.pop_back();
    for (auto& child : node->getChildren()) todo.push_back(child.get());
    if (node->getType() == xml::NodeType::PARTICIPANT) {
      auto* data = static_cast<xml::DataNode<eprosima::fastrtps::ParticipantAttributes>*>(node);
      nodes[data->getAttributes().at("profile_name")] = node;
    } else if (node->getType() == xml::NodeType::PUBLISHER) {
      auto* data = static_cast<xml::DataNode<eprosima::fastrtps::PublisherAttributes>*>(node);
      nodes[data->getAttributes().at("profile_name")] = node;
    }
  }
  return nodes;
}

TEST(ProfilesTest, LanProfileUsesAllInterfacesWithTheSameWriterQos) {
  // The loopback file goes into the factory as Sextant loads it; the LAN file is only parsed.
  internal::ParticipantQos(108, testing::LoopbackProfile(), false, "t");
  xml::up_base_node_t lan_root;
  auto lan = ProfileNodes(testing::ConfigFile("sextant-lan.xml"), &lan_root);
  for (const char* name : {internal::kParticipantProfile, internal::kPoseWriterProfile,
                           internal::kStatusWriterProfile}) {
    ASSERT_EQ(lan.count(name), 1u) << name;
  }
  const auto* participant = static_cast<xml::DataNode<eprosima::fastrtps::ParticipantAttributes>*>(
                                lan[internal::kParticipantProfile])
                                ->get();
  EXPECT_TRUE(participant->rtps.useBuiltinTransports);
  EXPECT_TRUE(participant->rtps.userTransports.empty());
  EXPECT_TRUE(participant->rtps.builtin.initialPeersList.empty());
  EXPECT_EQ(participant->rtps.builtin.discovery_config.leaseDuration_announcementperiod,
            internal::kAnnouncementPeriod);
  for (const char* name : {internal::kPoseWriterProfile, internal::kStatusWriterProfile}) {
    eprosima::fastrtps::PublisherAttributes loopback;
    ASSERT_EQ(xml::XMLProfileManager::fillPublisherAttributes(name, loopback),
              xml::XMLP_ret::XML_OK);
    using Node = xml::DataNode<eprosima::fastrtps::PublisherAttributes>;
    // Policy by policy: WriterQos::operator== compares empty partition payloads with
    // memcmp(nullptr, ...), which UBSan rejects (in Fast DDS's header).
    const eprosima::fastrtps::PublisherAttributes& other = *static_cast<Node*>(lan[name])->get();
    EXPECT_TRUE(other.qos.m_reliability == loopback.qos.m_reliability) << name;
    EXPECT_TRUE(other.qos.m_durability == loopback.qos.m_durability) << name;
    EXPECT_TRUE(other.qos.m_deadline == loopback.qos.m_deadline) << name;
    EXPECT_TRUE(other.qos.m_publishMode == loopback.qos.m_publishMode) << name;
    EXPECT_TRUE(other.topic.historyQos == loopback.topic.historyQos) << name;
    EXPECT_TRUE(other.topic.resourceLimitsQos == loopback.topic.resourceLimitsQos) << name;
    EXPECT_EQ(other.historyMemoryPolicy, loopback.historyMemoryPolicy) << name;
  }
}

}  // namespace
}  // namespace sextant::dds
