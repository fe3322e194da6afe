// Discovery Server settings on a participant's QoS (lib/dds/include/sextant/dds/discovery.h).
#pragma once

#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>

#include "sextant/dds/discovery.h"

namespace sextant::dds::internal {

// ChooseDiscovery(option, "discovery_server", super_client), and with loopback_only (the
// built-in settings without allow_lan) CheckServersOnLoopback. Throws InputError.
DiscoveryChoice CheckedDiscovery(const std::string& option, bool super_client, bool loopback_only);

// Makes the participant a CLIENT (or SUPER_CLIENT) of choice.servers, with no initial peers and
// no multicast discovery locators. With no servers it leaves the QoS as it is. A profiles
// participant that already chooses a protocol other than SIMPLE keeps it: an error when the
// servers came from an option, ignored (as Fast DDS ignores it) when they came from
// ROS_DISCOVERY_SERVER. Throws InputError naming choice.field.
//
// Fast DDS 2.9 would otherwise apply ROS_DISCOVERY_SERVER itself to every SIMPLE participant
// (DomainParticipantImpl::enable, RTPSDomainImpl::clientServerEnvironmentCreationOverride): it
// parses it again with rules of its own and, on a value it cannot parse, silently keeps
// multicast. Setting the protocol here means Sextant's parse is the only one.
// With loopback_only (the built-in settings without allow_lan) the discovery unicast locator is
// 127.0.0.1 explicitly, so that Fast DDS adds no multicast listener (239.255.0.1) either.
void ApplyDiscovery(const DiscoveryChoice& choice, bool loopback_only,
                    eprosima::fastdds::dds::DomainParticipantQos* qos);

}  // namespace sextant::dds::internal
