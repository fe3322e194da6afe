// Writes MCAP files (https://mcap.dev/spec): chunked, uncompressed, indexed, with a summary, so
// that indexed readers (Foxglove, `ros2 bag` through the mcap library) seek straight to the data.
// The file is streamed to a temporary name beside the target and renamed over it by Close(), so
// an aborted recording never leaves a half-written target.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <span>
#include <string>

namespace sextant::record {

struct McapWriterOptions {
  std::string profile = "ros2";  // the Header's profile (mcap.dev/spec/registry)
  std::string library;           // the Header's library; empty: "sextant <version>"
  // A chunk is written once its records reach this size (and at Close()).
  std::size_t chunk_size = 1 << 20;
  void Check() const;  // throws InputError naming the field
};

class McapWriter {
 public:
  // Creates `path`'s temporary file and writes the magic and the Header. Throws IoError naming
  // the path (missing folder, permission denied).
  explicit McapWriter(const std::filesystem::path& path, McapWriterOptions options = {});
  ~McapWriter();  // unless closed: removes the temporary file, the target stays as it was
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  // Ids count from 1 in the order added. The Schema (Channel) record goes into the current chunk,
  // before any message that refers to it, and into the summary.
  std::uint16_t AddSchema(const std::string& name, const std::string& encoding,
                          const std::string& data);
  // schema_id 0: no schema. Throws InputError for an unknown schema id.
  std::uint16_t AddChannel(const std::string& topic, const std::string& message_encoding,
                           std::uint16_t schema_id,
                           const std::map<std::string, std::string>& metadata);
  // Throws InputError for an unknown channel id, IoError when the disk refuses the chunk.
  void WriteMessage(std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time_ns,
                    std::uint64_t publish_time_ns, std::span<const std::byte> data);
  // Writes the last chunk, the summary and the Footer, flushes to disk and renames the file to
  // its path. Throws IoError; the temporary file is then removed.
  void Close();

  std::uint64_t message_count() const;
  std::uint64_t bytes_written() const;  // so far, to the temporary file
  const std::filesystem::path& path() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace sextant::record
