#include "sextant/dds/participant.h"

#include <fmt/format.h>

#include <fastdds/dds/topic/TypeSupport.hpp>

#include "discovery_qos.h"
#include "participant_impl.h"
#include "qos.h"
#include "sextant/core/error.h"
#include "sextant/dds/publisher.h"

namespace sextant::dds {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

void ParticipantOptions::Check() const {
  internal::CheckDomainAndProfiles(domain, profiles);
  if (allow_lan && !profiles.empty()) {
    throw InputError(
        "allow_lan: applies only to the built-in settings; with a profiles file the file "
        "chooses the transports");
  }
  ChooseDiscovery(discovery_server, "discovery_server");  // servers on loopback: at Create
  if (name.empty() || name.size() > 255) {
    throw InputError(fmt::format("name: '{}' must have 1..255 characters", name));
  }
}

Participant::Impl::~Impl() { internal::DeleteParticipant(participant); }

fdds::Topic* Participant::Impl::Topic(fdds::TopicDataType* type, std::string_view name) {
  fdds::TypeSupport support(type);
  std::lock_guard lock(mutex);
  if (participant->find_type(support.get_type_name()).empty() &&
      support.register_type(participant) != ReturnCode_t::RETCODE_OK) {
    throw IoError(fmt::format("DDS: cannot register type {}", support.get_type_name()));
  }
  if (auto found = topics.find(name); found != topics.end()) return found->second;
  fdds::Topic* topic = participant->create_topic(std::string(name), support.get_type_name(),
                                                 fdds::TOPIC_QOS_DEFAULT);
  if (topic == nullptr) throw IoError(fmt::format("DDS: cannot create topic '{}'", name));
  topics.emplace(std::string(name), topic);
  return topic;
}

std::shared_ptr<Participant> Participant::Create(const ParticipantOptions& options) {
  options.Check();
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  fdds::DomainParticipantQos qos =
      internal::ParticipantQos(options.domain, options.profiles, options.allow_lan, options.name);
  const bool loopback_only = options.profiles.empty() && !options.allow_lan;
  internal::ApplyDiscovery(
      internal::CheckedDiscovery(options.discovery_server, false, loopback_only), loopback_only,
      &qos);
  if (options.enclave) internal::AddSecurity(*options.enclave, &qos);
  impl->participant = internal::CreateParticipant(options.domain, qos);
  return std::shared_ptr<Participant>(new Participant(std::move(impl)));
}

Participant::Participant(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Participant::~Participant() = default;

const ParticipantOptions& Participant::options() const { return impl_->options; }

}  // namespace sextant::dds
