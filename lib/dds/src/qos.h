// The participant and QoS settings that Participant, Publisher and Subscriber share: the XML
// profiles file, or the same loopback-only settings built in code.
#pragma once

#include <fastdds/rtps/common/Time_t.h>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <filesystem>
#include <string>
#include <string_view>

#include "sextant/dds/publisher.h"
#include "sextant/security/enclave.h"

namespace sextant::dds::internal {

// Profile names every Sextant profiles file defines (config/dds/*.xml).
inline constexpr const char* kParticipantProfile = "sextant_participant";
inline constexpr const char* kPoseWriterProfile = "sextant_pose_writer";
inline constexpr const char* kStatusWriterProfile = "sextant_status_writer";

// How often Sextant's participants announce themselves (SPDP), unless a profiles file says.
inline const eprosima::fastrtps::Duration_t kAnnouncementPeriod{0, 500'000'000u};

// Loads `profiles` into the factory (once per process and file) and returns the participant
// profile's QoS; with an empty path, the built-in loopback-only UDPv4 settings (all interfaces
// and the builtin transports with allow_lan). A multicast initial peer without a port gets the
// domain's discovery multicast port. Throws InputError.
eprosima::fastdds::dds::DomainParticipantQos ParticipantQos(int domain,
                                                            const std::filesystem::path& profiles,
                                                            bool allow_lan,
                                                            const std::string& name);

// DDS-Security's builtin plugins with the enclave's files: PKI-DH authentication,
// Access-Permissions and AES-GCM-GMAC, as rmw_fastrtps sets them for a ROS 2 enclave.
void AddSecurity(const security::EnclaveFiles& enclave,
                 eprosima::fastdds::dds::DomainParticipantQos* qos);

// Throws IoError when Fast DDS refuses.
eprosima::fastdds::dds::DomainParticipant* CreateParticipant(
    int domain, const eprosima::fastdds::dds::DomainParticipantQos& qos,
    eprosima::fastdds::dds::DomainParticipantListener* listener = nullptr);
// Deletes every entity of the participant, then the participant; null is a no-op.
void DeleteParticipant(eprosima::fastdds::dds::DomainParticipant* participant) noexcept;

// RELIABLE, VOLATILE, KEEP_LAST 1, preallocated history, no data sharing, the deadline (0:
// none). From the sextant_pose_writer profile when `profiles` is set (the deadline, and the
// reliability unless kProfile, still win).
eprosima::fastdds::dds::DataWriterQos PoseWriterQos(eprosima::fastdds::dds::Publisher* publisher,
                                                    const std::filesystem::path& profiles,
                                                    int deadline_ms, PoseReliability reliability);
// RELIABLE, TRANSIENT_LOCAL, KEEP_LAST 1; from sextant_status_writer when `profiles` is set.
eprosima::fastdds::dds::DataWriterQos StatusWriterQos(eprosima::fastdds::dds::Publisher* publisher,
                                                      const std::filesystem::path& profiles);
// Readers are always configured in code: BEST_EFFORT or RELIABLE, VOLATILE, KEEP_LAST `depth`.
eprosima::fastdds::dds::DataReaderQos PoseReaderQos(bool reliable, int depth);
// RELIABLE, TRANSIENT_LOCAL, KEEP_LAST 1: gets the last status of a writer that was up first.
eprosima::fastdds::dds::DataReaderQos StatusReaderQos();

std::string_view QosPolicyName(std::uint32_t policy_id);

// Throws InputError unless `domain` is 0..kMaxDomainId and `profiles` is empty or a file.
void CheckDomainAndProfiles(int domain, const std::filesystem::path& profiles);

}  // namespace sextant::dds::internal
