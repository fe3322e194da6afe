// Discovery Server settings: the server lists as the config, the command line and
// ROS_DISCOVERY_SERVER give them, and the QoS a participant gets from them.
#include <gtest/gtest.h>

#include <fastrtps/utils/IPLocator.h>
#include <cstdlib>

#include "discovery_qos.h"  // lib/dds/src
#include "qos.h"            // lib/dds/src
#include "sextant/dds/discovery.h"
#include "sextant/dds/participant.h"
#include "sextant/dds/publisher.h"
#include "sextant/dds/subscriber.h"
#include "sextant/testing/errors.h"

namespace sextant::dds {
namespace {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::rtps::DiscoveryProtocol_t;
using eprosima::fastrtps::rtps::IPLocator;

class DiscoveryServerOptionsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    unsetenv(kDiscoveryServerVariable);
    unsetenv(kSuperClientVariable);
  }
  void TearDown() override { SetUp(); }
};

TEST_F(DiscoveryServerOptionsTest, ParsesServersByPosition) {
  const std::vector<DiscoveryServer> servers =
      ParseDiscoveryServers(" 127.0.0.1:11811 ;; localhost:4000;", "f", true);
  ASSERT_EQ(servers.size(), 2u);
  EXPECT_EQ(servers[0].id, 0);
  EXPECT_EQ(servers[0].ipv4, "127.0.0.1");
  EXPECT_EQ(servers[0].port, 11811);
  EXPECT_EQ(servers[1].id, 2);
  EXPECT_EQ(servers[1].host, "localhost");
  EXPECT_EQ(servers[1].ipv4, "127.0.0.1");
  EXPECT_EQ(servers[1].port, 4000);
  // ROS_DISCOVERY_SERVER's entries may leave the port out, as ROS 2's do.
  EXPECT_EQ(ParseDiscoveryServers("127.0.0.1", "f", false)[0].port, kDefaultDiscoveryServerPort);
}

TEST_F(DiscoveryServerOptionsTest, BadServersNameTheField) {
  for (const auto& [list, expected] : std::vector<std::pair<std::string, std::string>>{
           {"127.0.0.1", "f: server 0 '127.0.0.1': no port (host:port"},
           {"127.0.0.1:", "f: server 0 '127.0.0.1:': no port after ':'"},
           {"127.0.0.1:0", "f: server 0 '127.0.0.1:0': port 0 is not in 1..65535"},
           {"127.0.0.1:1;127.0.0.1:65536",
            "f: server 1 '127.0.0.1:65536': port 65536 is not in 1..65535"},
           {"127.0.0.1:-1", "the port is not a number 1..65535"},
           {":11811", "f: server 0 ':11811': no host"},
           {"no-such-host.invalid:1", "f: cannot resolve host 'no-such-host.invalid'"},
           {"[::1]:11811", "IPv6 is not supported"},
           {"", "f: '' names no server"},
           {";;", "f: ';;' names no server"},
       }) {
    EXPECT_NE(testing::InputErrorOf([&] { ParseDiscoveryServers(list, "f", true); }).find(expected),
              std::string::npos)
        << list;
  }
  std::string many;
  for (int i = 0; i < 256; ++i) many += ";";
  EXPECT_NE(testing::InputErrorOf([&] {
              ParseDiscoveryServers(many + "127.0.0.1:1", "f", true);
            }).find("more than 256 entries"),
            std::string::npos);
}

// The option wins over ROS_DISCOVERY_SERVER; without either, simple discovery.
TEST_F(DiscoveryServerOptionsTest, TheOptionWinsOverTheEnvironment) {
  EXPECT_TRUE(ChooseDiscovery("", "opt").servers.empty());
  setenv(kDiscoveryServerVariable, "127.0.0.1", 1);
  DiscoveryChoice env = ChooseDiscovery("", "opt");
  ASSERT_EQ(env.servers.size(), 1u);
  EXPECT_EQ(env.servers[0].port, 11811);
  EXPECT_EQ(env.field, kDiscoveryServerVariable);
  EXPECT_FALSE(env.super_client);
  DiscoveryChoice option = ChooseDiscovery("127.0.0.1:5000", "opt");
  ASSERT_EQ(option.servers.size(), 1u);
  EXPECT_EQ(option.servers[0].port, 5000);
  EXPECT_EQ(option.field, "opt");
  setenv(kSuperClientVariable, "TRUE", 1);
  EXPECT_TRUE(ChooseDiscovery("127.0.0.1:5000", "opt").super_client);
  EXPECT_TRUE(ChooseDiscovery("", "opt").super_client);
  setenv(kSuperClientVariable, "maybe", 1);
  EXPECT_NE(testing::InputErrorOf([] {
              ChooseDiscovery("", "opt");
            }).find("ROS_SUPER_CLIENT: 'maybe' is none of"),
            std::string::npos);
  unsetenv(kDiscoveryServerVariable);  // without servers the variable means nothing
  EXPECT_TRUE(testing::InputErrorOf([] { ChooseDiscovery("", "opt"); }).empty());
  setenv(kDiscoveryServerVariable, "127.0.0.1", 1);
  setenv(kSuperClientVariable, "0", 1);
  setenv(kDiscoveryServerVariable, "127.0.0.1:1;x:y", 1);
  EXPECT_NE(testing::InputErrorOf([] {
              ChooseDiscovery("", "opt");
            }).find("ROS_DISCOVERY_SERVER: server 1 'x:y': the port is not a number"),
            std::string::npos);
}

TEST_F(DiscoveryServerOptionsTest, ClientQosHasTheServersAndNoMulticast) {
  fdds::DomainParticipantQos qos = internal::ParticipantQos(221, "", false, "t");
  internal::ApplyDiscovery(ChooseDiscovery("127.0.0.1:7000;;127.0.0.2:7002", "opt"), true, &qos);
  const auto& builtin = qos.wire_protocol().builtin;
  EXPECT_EQ(builtin.discovery_config.discoveryProtocol, DiscoveryProtocol_t::CLIENT);
  ASSERT_EQ(builtin.discovery_config.m_DiscoveryServers.size(), 2u);
  const auto& second = builtin.discovery_config.m_DiscoveryServers.back();
  EXPECT_EQ(second.guidPrefix.value[2], 2);  // 44.53.<id>.5f...: fast-discovery-server -i 2
  EXPECT_EQ(second.guidPrefix.value[0], 0x44);
  ASSERT_EQ(second.metatrafficUnicastLocatorList.size(), 1u);
  const auto& locator = *second.metatrafficUnicastLocatorList.begin();
  EXPECT_EQ(IPLocator::ip_to_string(locator), "127.0.0.2");
  EXPECT_EQ(locator.port, 7002u);
  EXPECT_TRUE(builtin.initialPeersList.empty());
  EXPECT_TRUE(builtin.metatrafficMulticastLocatorList.empty());
  ASSERT_EQ(builtin.metatrafficUnicastLocatorList.size(), 1u);
  EXPECT_EQ(IPLocator::ip_to_string(*builtin.metatrafficUnicastLocatorList.begin()), "127.0.0.1");

  fdds::DomainParticipantQos super = internal::ParticipantQos(221, "", false, "t");
  internal::ApplyDiscovery(ChooseDiscovery("127.0.0.1:7000", "opt", true), true, &super);
  EXPECT_EQ(super.wire_protocol().builtin.discovery_config.discoveryProtocol,
            DiscoveryProtocol_t::SUPER_CLIENT);
  // No servers: the QoS stays simple discovery, as built.
  fdds::DomainParticipantQos simple = internal::ParticipantQos(221, "", false, "t");
  internal::ApplyDiscovery(ChooseDiscovery("", "opt"), true, &simple);
  EXPECT_EQ(simple.wire_protocol().builtin.discovery_config.discoveryProtocol,
            DiscoveryProtocol_t::SIMPLE);
  EXPECT_EQ(simple.wire_protocol().builtin.initialPeersList.size(), 2u);
}

// A profile that chooses its own discovery keeps it: an option is then an error, the variable
// is ignored (as Fast DDS ignores it).
TEST_F(DiscoveryServerOptionsTest, AProfilesOwnProtocolWins) {
  fdds::DomainParticipantQos qos;
  qos.wire_protocol().builtin.discovery_config.discoveryProtocol = DiscoveryProtocol_t::CLIENT;
  EXPECT_NE(testing::InputErrorOf([&] {
              internal::ApplyDiscovery(ChooseDiscovery("127.0.0.1:1", "discovery_server"), false,
                                       &qos);
            }).find("discovery_server: the profiles file's participant already chooses"),
            std::string::npos);
  setenv(kDiscoveryServerVariable, "127.0.0.1:1", 1);
  internal::ApplyDiscovery(ChooseDiscovery("", "discovery_server"), false, &qos);
  EXPECT_TRUE(qos.wire_protocol().builtin.discovery_config.m_DiscoveryServers.empty());
}

TEST_F(DiscoveryServerOptionsTest, OptionsCheckTheirServers) {
  ParticipantOptions participant;
  participant.domain = 221;
  participant.discovery_server = "127.0.0.1";
  EXPECT_NE(testing::InputErrorOf([&] {
              participant.Check();
            }).find("discovery_server: server 0 '127.0.0.1': no port"),
            std::string::npos);
  // The built-in settings reach loopback only; allow_lan reaches the LAN's servers.
  participant.discovery_server = "192.0.2.1:11811";
  EXPECT_NE(testing::InputErrorOf([&] {
              Participant::Create(participant);
            }).find("discovery_server: server 0 '192.0.2.1' (192.0.2.1) is not on loopback"),
            std::string::npos);
  PublisherOptions publisher;
  publisher.discovery_server = "127.0.0.1:99999";
  EXPECT_NE(testing::InputErrorOf([&] { publisher.Check(); }).find("discovery_server: server 0"),
            std::string::npos);
  SubscriberOptions subscriber;
  subscriber.discovery_server = "nowhere.invalid:1";
  EXPECT_NE(testing::InputErrorOf([&] {
              subscriber.Check();
            }).find("discovery_server: cannot resolve host 'nowhere.invalid'"),
            std::string::npos);
  setenv(kDiscoveryServerVariable, "127.0.0.1:0", 1);
  SubscriberOptions from_env;
  EXPECT_NE(testing::InputErrorOf([&] { from_env.Check(); }).find("ROS_DISCOVERY_SERVER: "),
            std::string::npos);
}

}  // namespace
}  // namespace sextant::dds
