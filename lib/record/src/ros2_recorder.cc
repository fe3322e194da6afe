#include "sextant/record/ros2_recorder.h"

#include <fmt/format.h>

#include <algorithm>
#include <optional>

#include "sextant/core/error.h"
#include "sextant/record/ros2_schemas.h"

namespace sextant::record {

Ros2Recorder::Ros2Recorder(const std::filesystem::path& path, McapWriterOptions options)
    : writer_(path, std::move(options)) {}

void Ros2Recorder::Write(const std::string& topic, const std::string& type,
                         std::span<const std::byte> cdr, std::int64_t log_time_ns,
                         std::int64_t publish_time_ns) {
  std::lock_guard lock(mutex_);
  auto channel = channels_.find(topic);
  if (channel == channels_.end()) {
    auto schema = schemas_.find(type);
    if (schema == schemas_.end()) {
      const std::optional<std::string> definition = Ros2MessageDefinition(type);
      if (!definition) {
        throw InputError(
            fmt::format("recording '{}': no ros2msg definition of its type '{}'", topic, type));
      }
      schema = schemas_.emplace(type, writer_.AddSchema(type, "ros2msg", *definition)).first;
    }
    // rosbag2 reads offered_qos_profiles when present; the writers' QoS is not known here.
    const std::uint16_t id =
        writer_.AddChannel(topic, "cdr", schema->second, {{"offered_qos_profiles", ""}});
    channel = channels_.emplace(topic, Channel{id, type, 0}).first;
  } else if (channel->second.type != type) {
    throw InputError(fmt::format("recording '{}': type '{}' after '{}' on the same topic", topic,
                                 type, channel->second.type));
  }
  const auto log_time = static_cast<std::uint64_t>(std::max<std::int64_t>(log_time_ns, 0));
  const std::uint64_t publish_time =
      publish_time_ns > 0 ? static_cast<std::uint64_t>(publish_time_ns) : log_time;
  writer_.WriteMessage(channel->second.id, channel->second.sequence++, log_time, publish_time, cdr);
}

void Ros2Recorder::Close() {
  std::lock_guard lock(mutex_);
  writer_.Close();
}

std::uint64_t Ros2Recorder::message_count() const {
  std::lock_guard lock(mutex_);
  return writer_.message_count();
}

std::uint64_t Ros2Recorder::bytes_written() const {
  std::lock_guard lock(mutex_);
  return writer_.bytes_written();
}

std::size_t Ros2Recorder::topic_count() const {
  std::lock_guard lock(mutex_);
  return channels_.size();
}

}  // namespace sextant::record
