#include "qos.h"

#include <fmt/format.h>

#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/log/Log.hpp>
#include <fastdds/dds/log/StdoutErrConsumer.hpp>
#include <memory>
#include <mutex>
#include <set>

#include "sextant/core/error.h"
#include "sextant/dds/publisher.h"

namespace sextant::dds::internal {
namespace {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::rtps::IPLocator;
using eprosima::fastrtps::rtps::Locator_t;
using eprosima::fastrtps::types::ReturnCode_t;

// Fast DDS logs to stdout by default; Sextant's stdout carries data (`sextant echo`), so its
// messages go to stderr with spdlog's.
void UseStderrForFastDdsLog() {
  static std::once_flag once;
  std::call_once(once, [] {
    fdds::Log::ClearConsumers();
    fdds::Log::RegisterConsumer(std::make_unique<fdds::StdoutErrConsumer>());
  });
}

void LoadProfilesOnce(const std::filesystem::path& profiles) {
  // The factory is process-wide and refuses a second load of the same profile names, so each
  // file is loaded once. Start-up only, hence the mutex.
  static std::mutex mutex;
  static std::set<std::string> loaded;
  std::error_code error;
  const std::filesystem::path canonical = std::filesystem::canonical(profiles, error);
  if (error) ThrowInputError(profiles, "cannot open the DDS profiles file: " + error.message());
  std::lock_guard lock(mutex);
  if (loaded.count(canonical.string()) > 0) return;
  if (fdds::DomainParticipantFactory::get_instance()->load_XML_profiles_file(canonical.string()) !=
      ReturnCode_t::RETCODE_OK) {
    ThrowInputError(profiles, "Fast DDS cannot load this XML profiles file (its log says why)");
  }
  loaded.insert(canonical.string());
}

Locator_t UdpLocator(const char* address) {
  Locator_t locator;  // port 0: Fast DDS fills in the domain's well-known ports
  locator.kind = LOCATOR_KIND_UDPv4;
  IPLocator::setIPv4(locator, address);
  return locator;
}

}  // namespace

fdds::DomainParticipantQos ParticipantQos(int domain, const std::filesystem::path& profiles,
                                          bool allow_lan, const std::string& name) {
  UseStderrForFastDdsLog();
  fdds::DomainParticipantQos qos;  // the class default, untouched by any default XML profile
  // Fast DDS 2.9 sends a participant's first announcement before it starts receiving
  // (RTPSParticipantImpl::enable), so the immediate reply of a participant already running is
  // sometimes lost, and the two match only at that one's next announcement: 3 s apart by
  // default (sextantd waited 2.2-3.0 s for a running reader in 8 of 24 starts). Announcing
  // every 0.5 s bounds that wait for Sextant's own participants, on either side of a restart.
  qos.wire_protocol().builtin.discovery_config.leaseDuration_announcementperiod =
      kAnnouncementPeriod;
  if (!profiles.empty()) {
    LoadProfilesOnce(profiles);
    if (fdds::DomainParticipantFactory::get_instance()->get_participant_qos_from_profile(
            kParticipantProfile, qos) != ReturnCode_t::RETCODE_OK) {
      ThrowInputError(profiles, fmt::format("no participant profile '{}'", kParticipantProfile));
    }
  } else if (!allow_lan) {
    // What config/dds/sextant-loopback.xml says: UDPv4 on 127.0.0.1 only (no SHM, so nothing
    // in /dev/shm), and discovery by multicast on lo plus unicast to 127.0.0.1 (Cyclone DDS
    // with multicast off only hears the latter).
    auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
    udp->interfaceWhiteList.emplace_back("127.0.0.1");
    qos.transport().user_transports.push_back(udp);
    qos.transport().use_builtin_transports = false;
    auto& peers = qos.wire_protocol().builtin.initialPeersList;
    peers.clear();
    peers.push_back(UdpLocator("239.255.0.1"));
    peers.push_back(UdpLocator("127.0.0.1"));
  }
  // Fast DDS expands an initial peer without a port to the unicast ports of participant
  // indices 0..4, even for a multicast address: 239.255.0.1 then reaches no one, and
  // participants with index 5 or more (a process's sixth participant) are never discovered.
  // Measured in tests/dds; the multicast peer gets the domain's discovery port instead.
  const std::uint32_t spdp_port =
      qos.wire_protocol().port.getMulticastPort(static_cast<std::uint32_t>(domain));
  for (Locator_t& peer : qos.wire_protocol().builtin.initialPeersList) {
    if (peer.port == 0 && IPLocator::isMulticast(peer)) peer.port = spdp_port;
  }
  qos.name(name);
  return qos;
}

void AddSecurity(const security::EnclaveFiles& enclave, fdds::DomainParticipantQos* qos) {
  auto& properties = qos->properties().properties();
  const auto set = [&](const std::string& name, const std::string& value) {
    properties.emplace_back(name, value);
  };
  const auto file = [](const std::filesystem::path& path) {
    return "file://" + std::filesystem::absolute(path).string();  // Fast DDS wants file://
  };
  set("dds.sec.auth.plugin", "builtin.PKI-DH");
  set("dds.sec.auth.builtin.PKI-DH.identity_ca", file(enclave.identity_ca));
  set("dds.sec.auth.builtin.PKI-DH.identity_certificate", file(enclave.certificate));
  set("dds.sec.auth.builtin.PKI-DH.private_key", file(enclave.private_key));
  set("dds.sec.access.plugin", "builtin.Access-Permissions");
  set("dds.sec.access.builtin.Access-Permissions.permissions_ca", file(enclave.permissions_ca));
  set("dds.sec.access.builtin.Access-Permissions.governance", file(enclave.governance));
  set("dds.sec.access.builtin.Access-Permissions.permissions", file(enclave.permissions));
  set("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
}

fdds::DomainParticipant* CreateParticipant(int domain, const fdds::DomainParticipantQos& qos,
                                           fdds::DomainParticipantListener* listener) {
  fdds::DomainParticipant* participant =
      fdds::DomainParticipantFactory::get_instance()->create_participant(
          static_cast<fdds::DomainId_t>(domain), qos, listener, fdds::StatusMask::none());
  if (participant == nullptr) {
    throw IoError(fmt::format(
        "cannot create a DDS participant on domain {} (Fast DDS's log says why)", domain));
  }
  return participant;
}

void DeleteParticipant(fdds::DomainParticipant* participant) noexcept {
  if (participant == nullptr) return;
  participant->delete_contained_entities();
  fdds::DomainParticipantFactory::get_instance()->delete_participant(participant);
}

fdds::DataWriterQos PoseWriterQos(fdds::Publisher* publisher, const std::filesystem::path& profiles,
                                  int deadline_ms, PoseReliability reliability) {
  fdds::DataWriterQos qos;
  if (!profiles.empty()) {
    if (publisher->get_datawriter_qos_from_profile(kPoseWriterProfile, qos) !=
        ReturnCode_t::RETCODE_OK) {
      ThrowInputError(profiles, fmt::format("no data writer profile '{}'", kPoseWriterProfile));
    }
  } else {
    qos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
    qos.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
    qos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
    qos.history().depth = 1;
    // One camera per publisher: one instance, one sample. Preallocating it (with payloads of
    // the type's bounded size) is what keeps PublishPose free of allocation.
    qos.resource_limits().max_instances = 1;
    qos.resource_limits().max_samples_per_instance = 1;
    qos.resource_limits().max_samples = 1;
    qos.resource_limits().allocated_samples = 1;
    qos.resource_limits().extra_samples = 1;
    qos.endpoint().history_memory_policy = eprosima::fastrtps::rtps::PREALLOCATED_MEMORY_MODE;
    qos.publish_mode().kind = fdds::SYNCHRONOUS_PUBLISH_MODE;
    qos.data_sharing().off();
  }
  if (deadline_ms > 0) {
    qos.deadline().period = eprosima::fastrtps::Duration_t(
        deadline_ms / 1000, static_cast<std::uint32_t>((deadline_ms % 1000) * 1000000));
  } else {
    qos.deadline().period = eprosima::fastrtps::c_TimeInfinite;
  }
  if (reliability == PoseReliability::kReliable) {
    qos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  } else if (reliability == PoseReliability::kBestEffort) {
    qos.reliability().kind = fdds::BEST_EFFORT_RELIABILITY_QOS;
  }
  return qos;
}

fdds::DataWriterQos StatusWriterQos(fdds::Publisher* publisher,
                                    const std::filesystem::path& profiles) {
  fdds::DataWriterQos qos;
  if (!profiles.empty()) {
    if (publisher->get_datawriter_qos_from_profile(kStatusWriterProfile, qos) !=
        ReturnCode_t::RETCODE_OK) {
      ThrowInputError(profiles, fmt::format("no data writer profile '{}'", kStatusWriterProfile));
    }
    return qos;
  }
  qos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  qos.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
  qos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  qos.history().depth = 1;
  // Status strings are unbounded; it is published about once a second, so reallocating is fine.
  qos.endpoint().history_memory_policy =
      eprosima::fastrtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
  qos.data_sharing().off();
  return qos;
}

fdds::DataReaderQos PoseReaderQos(bool reliable, int depth) {
  fdds::DataReaderQos qos;
  qos.reliability().kind =
      reliable ? fdds::RELIABLE_RELIABILITY_QOS : fdds::BEST_EFFORT_RELIABILITY_QOS;
  qos.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
  qos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  qos.history().depth = depth;
  qos.endpoint().history_memory_policy =
      eprosima::fastrtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
  qos.data_sharing().off();
  return qos;
}

fdds::DataReaderQos StatusReaderQos() {
  fdds::DataReaderQos qos;
  qos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  qos.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
  qos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  qos.history().depth = 1;
  qos.endpoint().history_memory_policy =
      eprosima::fastrtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
  qos.data_sharing().off();
  return qos;
}

std::string_view QosPolicyName(std::uint32_t policy_id) {
  switch (policy_id) {
    case fdds::DURABILITY_QOS_POLICY_ID:
      return "DURABILITY";
    case fdds::DEADLINE_QOS_POLICY_ID:
      return "DEADLINE";
    case fdds::LIVELINESS_QOS_POLICY_ID:
      return "LIVELINESS";
    case fdds::RELIABILITY_QOS_POLICY_ID:
      return "RELIABILITY";
    case fdds::OWNERSHIP_QOS_POLICY_ID:
      return "OWNERSHIP";
    case fdds::PARTITION_QOS_POLICY_ID:
      return "PARTITION";
    case fdds::DESTINATIONORDER_QOS_POLICY_ID:
      return "DESTINATION_ORDER";
    case fdds::DATAREPRESENTATION_QOS_POLICY_ID:
      return "DATA_REPRESENTATION";
    case fdds::DISABLEPOSITIVEACKS_QOS_POLICY_ID:
      return "DISABLE_POSITIVE_ACKS";
    default:
      return "other";
  }
}

void CheckDomainAndProfiles(int domain, const std::filesystem::path& profiles) {
  if (domain < 0 || domain > kMaxDomainId) {
    throw InputError(fmt::format("domain: {} is not a DDS domain id 0..{}", domain, kMaxDomainId));
  }
  std::error_code error;
  if (!profiles.empty() && !std::filesystem::is_regular_file(profiles, error)) {
    ThrowInputError(profiles, "profiles: no such file");
  }
}

}  // namespace sextant::dds::internal
