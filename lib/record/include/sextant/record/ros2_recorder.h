// Records ROS 2 messages, as CDR, into an MCAP file of the ros2 profile: a ros2msg schema per
// type and a cdr channel per topic, made when a topic first shows up. Safe to call from several
// threads (DDS callbacks).
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <mutex>
#include <span>
#include <string>

#include "sextant/record/mcap_writer.h"

namespace sextant::record {

class Ros2Recorder {
 public:
  // Creates the file's temporary (McapWriter); throws IoError naming the path.
  explicit Ros2Recorder(const std::filesystem::path& path, McapWriterOptions options = {});

  // `topic` is the ROS name (/cam/pose), `type` the ROS type (geometry_msgs/msg/PoseStamped),
  // `cdr` the message with its encapsulation header. Times are CLOCK_REALTIME ns; publish time
  // 0 (unknown) records the log time. Throws InputError for a type without a definition here
  // (ros2_schemas.h), IoError from the disk.
  void Write(const std::string& topic, const std::string& type, std::span<const std::byte> cdr,
             std::int64_t log_time_ns, std::int64_t publish_time_ns);
  // Finishes the file and renames it to its path (McapWriter::Close).
  void Close();

  std::uint64_t message_count() const;
  std::uint64_t bytes_written() const;
  std::size_t topic_count() const;

 private:
  struct Channel {
    std::uint16_t id = 0;
    std::string type;
    std::uint32_t sequence = 0;  // recorder-assigned, per channel (the spec asks one)
  };
  mutable std::mutex mutex_;
  McapWriter writer_;
  std::map<std::string, std::uint16_t> schemas_;  // by type
  std::map<std::string, Channel> channels_;       // by topic
};

}  // namespace sextant::record
