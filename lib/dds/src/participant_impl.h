// What a Participant holds for the publishers made on it: the Fast DDS participant and one
// topic per name (Fast DDS refuses a second topic of the same name in one participant, and
// every camera writes rt/tf and rt/diagnostics and reads rt/initialpose).
#pragma once

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <map>
#include <mutex>
#include <string>
#include <string_view>

#include "sextant/dds/participant.h"

namespace sextant::dds {

struct Participant::Impl {
  ParticipantOptions options;
  eprosima::fastdds::dds::DomainParticipant* participant = nullptr;
  std::mutex mutex;  // publishers are made and deleted on any thread (start-up and shutdown)
  std::map<std::string, eprosima::fastdds::dds::Topic*, std::less<>> topics;

  ~Impl();
  // The topic of this name, made the first time with `type` (which it owns; registered once).
  // Throws IoError.
  eprosima::fastdds::dds::Topic* Topic(eprosima::fastdds::dds::TopicDataType* type,
                                       std::string_view name);
};

}  // namespace sextant::dds
