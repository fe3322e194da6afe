#include "sextant/record/mcap_writer.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string_view>
#include <utility>
#include <vector>

#include "sextant/core/error.h"
#include "sextant/core/version.h"

namespace sextant::record {
namespace {

// mcap.dev/spec: "\x89MCAP0\r\n", the record opcodes and their fields.
constexpr std::string_view kMagic("\x89MCAP0\r\n", 8);
enum Opcode : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kStatistics = 0x0B,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

// Little-endian serialisation into a growing byte string.
class Bytes {
 public:
  void U8(std::uint8_t v) { bytes_.push_back(static_cast<char>(v)); }
  void U16(std::uint16_t v) { Le(v, 2); }
  void U32(std::uint32_t v) { Le(v, 4); }
  void U64(std::uint64_t v) { Le(v, 8); }
  void Raw(std::string_view v) { bytes_.append(v); }
  void String(std::string_view v) {
    U32(Checked32(v.size()));
    Raw(v);
  }
  void StringMap(const std::map<std::string, std::string>& map) {
    Bytes entries;
    for (const auto& [key, value] : map) {
      entries.String(key);
      entries.String(value);
    }
    String(entries.str());
  }
  // Appends <opcode><uint64 content length><content>.
  void Record(Opcode opcode, std::string_view content) {
    U8(opcode);
    U64(content.size());
    Raw(content);
  }
  const std::string& str() const { return bytes_; }
  std::size_t size() const { return bytes_.size(); }
  void clear() { bytes_.clear(); }

  static std::uint32_t Checked32(std::size_t n) {
    if (n > std::numeric_limits<std::uint32_t>::max()) {
      throw InputError(fmt::format("MCAP: a field of {} bytes exceeds the uint32 length", n));
    }
    return static_cast<std::uint32_t>(n);
  }

 private:
  void Le(std::uint64_t v, int n) {
    for (int i = 0; i < n; ++i) bytes_.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
  }
  std::string bytes_;
};

std::uint32_t Crc32(std::uint32_t crc, std::string_view bytes) {
  // zlib's crc32 takes uInt lengths: feed large buffers in pieces.
  while (!bytes.empty()) {
    const std::size_t n = std::min<std::size_t>(bytes.size(), 1u << 30);
    crc = static_cast<std::uint32_t>(
        crc32(crc, reinterpret_cast<const Bytef*>(bytes.data()), static_cast<uInt>(n)));
    bytes.remove_prefix(n);
  }
  return crc;
}

struct Schema {
  std::string name, encoding, data;
};
struct Channel {
  std::string topic, message_encoding;
  std::uint16_t schema_id = 0;
  std::map<std::string, std::string> metadata;
  std::uint64_t message_count = 0;
};
struct ChunkIndex {
  std::uint64_t start_time = 0, end_time = 0;
  std::uint64_t offset = 0, length = 0;
  std::map<std::uint16_t, std::uint64_t> message_index_offsets;
  std::uint64_t message_index_length = 0;
  std::uint64_t records_size = 0;
};

std::string SchemaContent(std::uint16_t id, const Schema& s) {
  Bytes b;
  b.U16(id);
  b.String(s.name);
  b.String(s.encoding);
  b.String(s.data);  // uint32 length-prefixed bytes, serialised like a string
  return b.str();
}

std::string ChannelContent(std::uint16_t id, const Channel& c) {
  Bytes b;
  b.U16(id);
  b.U16(c.schema_id);
  b.String(c.topic);
  b.String(c.message_encoding);
  b.StringMap(c.metadata);
  return b.str();
}

}  // namespace

void McapWriterOptions::Check() const {
  if (chunk_size == 0) throw InputError("chunk_size: must be at least 1 byte");
}

struct McapWriter::Impl {
  std::filesystem::path path;
  std::filesystem::path temporary;
  McapWriterOptions options;
  int fd = -1;
  bool closed = false;
  bool failed = false;       // a write failed: the file is cut somewhere, only removing it is left
  std::uint64_t offset = 0;  // bytes written to the file so far
  std::uint32_t data_crc = 0;     // over the file from its first byte to the DataEnd record
  std::vector<Schema> schemas;    // id = index + 1
  std::vector<Channel> channels;  // id = index + 1
  std::vector<ChunkIndex> chunk_indexes;
  std::uint64_t message_count = 0;
  std::uint64_t start_time = 0, end_time = 0;  // over every message

  // The open chunk: its records, and per channel the (log_time, offset) of its messages.
  Bytes chunk;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_messages;
  std::uint64_t chunk_start_time = 0, chunk_end_time = 0;

  void Write(std::string_view bytes, bool data_section) {
    if (data_section) data_crc = Crc32(data_crc, bytes);
    while (!bytes.empty()) {
      const ssize_t n = ::write(fd, bytes.data(), bytes.size());
      if (n < 0) {
        if (errno == EINTR) continue;
        failed = true;
        ThrowIoError("cannot write the MCAP file", path);
      }
      bytes.remove_prefix(static_cast<std::size_t>(n));
      offset += static_cast<std::uint64_t>(n);
    }
  }

  void FlushChunk() {
    if (chunk.size() == 0) return;
    ChunkIndex index;
    index.start_time = chunk_start_time;
    index.end_time = chunk_end_time;
    index.offset = offset;
    index.records_size = chunk.size();
    Bytes head;  // the Chunk record up to its records, which are written from `chunk` directly
    const std::string_view compression = "";
    const std::uint64_t content_length = 8 + 8 + 8 + 4 + 4 + compression.size() + 8 + chunk.size();
    head.U8(kChunk);
    head.U64(content_length);
    head.U64(chunk_start_time);
    head.U64(chunk_end_time);
    head.U64(chunk.size());  // uncompressed_size
    head.U32(Crc32(0, chunk.str()));
    head.String(compression);
    head.U64(chunk.size());
    Write(head.str(), true);
    Write(chunk.str(), true);
    index.length = 1 + 8 + content_length;

    Bytes indexes;  // one Message Index per channel of the chunk, right after it
    for (auto& [channel_id, entries] : chunk_messages) {
      // Receive times from several threads may interleave slightly; readers seek by time.
      std::stable_sort(entries.begin(), entries.end(),
                       [](const auto& a, const auto& b) { return a.first < b.first; });
      index.message_index_offsets[channel_id] = offset + indexes.size();
      Bytes content;
      content.U16(channel_id);
      content.U32(Bytes::Checked32(entries.size() * 16));
      for (const auto& [log_time, message_offset] : entries) {
        content.U64(log_time);
        content.U64(message_offset);
      }
      indexes.Record(kMessageIndex, content.str());
    }
    index.message_index_length = indexes.size();
    Write(indexes.str(), true);
    chunk_indexes.push_back(std::move(index));
    chunk.clear();
    chunk_messages.clear();
    chunk_start_time = chunk_end_time = 0;
  }

  // Data End, then the summary grouped by opcode, the Summary Offsets, the Footer and the magic.
  void Finish() {
    FlushChunk();
    Bytes data_end;
    data_end.U32(data_crc);
    Bytes data_end_record;
    data_end_record.Record(kDataEnd, data_end.str());
    Write(data_end_record.str(), true);

    const std::uint64_t summary_start = offset;
    Bytes summary;
    struct Group {
      Opcode opcode;
      std::uint64_t start, length;
    };
    std::vector<Group> groups;
    auto group = [&](Opcode opcode, std::size_t begin) {
      if (summary.size() > begin) {
        groups.push_back({opcode, summary_start + begin, summary.size() - begin});
      }
    };
    std::size_t begin = summary.size();
    for (std::size_t i = 0; i < schemas.size(); ++i) {
      summary.Record(kSchema, SchemaContent(static_cast<std::uint16_t>(i + 1), schemas[i]));
    }
    group(kSchema, begin);
    begin = summary.size();
    for (std::size_t i = 0; i < channels.size(); ++i) {
      summary.Record(kChannel, ChannelContent(static_cast<std::uint16_t>(i + 1), channels[i]));
    }
    group(kChannel, begin);

    begin = summary.size();
    Bytes statistics;
    statistics.U64(message_count);
    statistics.U16(static_cast<std::uint16_t>(schemas.size()));
    statistics.U32(static_cast<std::uint32_t>(channels.size()));
    statistics.U32(0);  // attachments
    statistics.U32(0);  // metadata
    statistics.U32(Bytes::Checked32(chunk_indexes.size()));
    statistics.U64(start_time);
    statistics.U64(end_time);
    Bytes counts;
    for (std::size_t i = 0; i < channels.size(); ++i) {
      counts.U16(static_cast<std::uint16_t>(i + 1));
      counts.U64(channels[i].message_count);
    }
    statistics.String(counts.str());
    summary.Record(kStatistics, statistics.str());
    group(kStatistics, begin);

    begin = summary.size();
    for (const ChunkIndex& c : chunk_indexes) {
      Bytes content;
      content.U64(c.start_time);
      content.U64(c.end_time);
      content.U64(c.offset);
      content.U64(c.length);
      Bytes offsets;
      for (const auto& [channel_id, index_offset] : c.message_index_offsets) {
        offsets.U16(channel_id);
        offsets.U64(index_offset);
      }
      content.String(offsets.str());
      content.U64(c.message_index_length);
      content.String("");           // compression
      content.U64(c.records_size);  // compressed_size
      content.U64(c.records_size);  // uncompressed_size
      summary.Record(kChunkIndex, content.str());
    }
    group(kChunkIndex, begin);

    const std::uint64_t summary_offset_start = summary_start + summary.size();
    for (const Group& g : groups) {
      Bytes content;
      content.U8(g.opcode);
      content.U64(g.start);
      content.U64(g.length);
      summary.Record(kSummaryOffset, content.str());
    }
    // The summary CRC runs from the summary's start through the Footer's summary_offset_start.
    Bytes footer_head;
    footer_head.U8(kFooter);
    footer_head.U64(8 + 8 + 4);
    footer_head.U64(summary_start);
    footer_head.U64(summary_offset_start);
    const std::uint32_t summary_crc = Crc32(Crc32(0, summary.str()), footer_head.str());
    Bytes tail;
    tail.Raw(summary.str());
    tail.Raw(footer_head.str());
    tail.U32(summary_crc);
    tail.Raw(kMagic);
    Write(tail.str(), false);
  }

  void RemoveTemporary() {
    if (fd >= 0) ::close(fd);
    fd = -1;
    std::remove(temporary.c_str());
  }
};

McapWriter::McapWriter(const std::filesystem::path& path, McapWriterOptions options)
    : impl_(std::make_unique<Impl>()) {
  options.Check();
  if (options.library.empty()) options.library = fmt::format("sextant {}", kGitDescribe);
  impl_->path = path;
  impl_->temporary = path.string() + ".part";
  impl_->options = std::move(options);
  // A recording is the user's; O_EXCL would refuse the leftover of a killed one, so truncate.
  impl_->fd = ::open(impl_->temporary.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (impl_->fd < 0) {
    ThrowIoError("MCAP: cannot create the recording's temporary file", impl_->temporary);
  }
  try {
    Bytes header;
    header.String(impl_->options.profile);
    header.String(impl_->options.library);
    Bytes start;
    start.Raw(kMagic);
    start.Record(kHeader, header.str());
    impl_->Write(start.str(), true);
  } catch (...) {
    impl_->RemoveTemporary();
    throw;
  }
}

McapWriter::~McapWriter() {
  if (!impl_->closed) impl_->RemoveTemporary();
}

std::uint16_t McapWriter::AddSchema(const std::string& name, const std::string& encoding,
                                    const std::string& data) {
  if (impl_->schemas.size() >= std::numeric_limits<std::uint16_t>::max()) {
    throw InputError("MCAP: more than 65535 schemas");
  }
  impl_->schemas.push_back({name, encoding, data});
  const auto id = static_cast<std::uint16_t>(impl_->schemas.size());
  impl_->chunk.Record(kSchema, SchemaContent(id, impl_->schemas.back()));
  return id;
}

std::uint16_t McapWriter::AddChannel(const std::string& topic, const std::string& message_encoding,
                                     std::uint16_t schema_id,
                                     const std::map<std::string, std::string>& metadata) {
  if (schema_id > impl_->schemas.size()) {
    throw InputError(fmt::format("MCAP: channel '{}': no schema {}", topic, schema_id));
  }
  if (impl_->channels.size() >= std::numeric_limits<std::uint16_t>::max()) {
    throw InputError("MCAP: more than 65535 channels");
  }
  impl_->channels.push_back({topic, message_encoding, schema_id, metadata, 0});
  const auto id = static_cast<std::uint16_t>(impl_->channels.size());
  impl_->chunk.Record(kChannel, ChannelContent(id, impl_->channels.back()));
  return id;
}

void McapWriter::WriteMessage(std::uint16_t channel_id, std::uint32_t sequence,
                              std::uint64_t log_time_ns, std::uint64_t publish_time_ns,
                              std::span<const std::byte> data) {
  Impl& w = *impl_;
  if (w.closed) throw InputError("MCAP: WriteMessage after Close");
  if (w.failed) throw IoError(fmt::format("MCAP: {}: an earlier write failed", w.path.string()));
  if (channel_id == 0 || channel_id > w.channels.size()) {
    throw InputError(fmt::format("MCAP: no channel {}", channel_id));
  }
  Bytes content;
  content.U16(channel_id);
  content.U32(sequence);
  content.U64(log_time_ns);
  content.U64(publish_time_ns);
  content.Raw(std::string_view(reinterpret_cast<const char*>(data.data()), data.size()));
  if (w.chunk_messages.empty()) w.chunk_start_time = w.chunk_end_time = log_time_ns;
  w.chunk_messages[channel_id].emplace_back(log_time_ns, w.chunk.size());
  w.chunk.Record(kMessage, content.str());
  w.chunk_start_time = std::min(w.chunk_start_time, log_time_ns);
  w.chunk_end_time = std::max(w.chunk_end_time, log_time_ns);
  if (w.message_count == 0) w.start_time = w.end_time = log_time_ns;
  w.start_time = std::min(w.start_time, log_time_ns);
  w.end_time = std::max(w.end_time, log_time_ns);
  ++w.message_count;
  ++w.channels[channel_id - 1].message_count;
  if (w.chunk.size() >= w.options.chunk_size) w.FlushChunk();
}

void McapWriter::Close() {
  Impl& w = *impl_;
  if (w.closed) return;
  try {
    if (w.failed) throw IoError(fmt::format("MCAP: {}: an earlier write failed", w.path.string()));
    w.Finish();
    if (::fsync(w.fd) != 0) ThrowIoError("cannot flush the MCAP file", w.path);
    const int fd = std::exchange(w.fd, -1);
    if (::close(fd) != 0) ThrowIoError("cannot close the MCAP file", w.path);
    if (std::rename(w.temporary.c_str(), w.path.c_str()) != 0) {
      ThrowIoError(fmt::format("cannot rename {} to", w.temporary.string()), w.path);
    }
  } catch (...) {
    w.failed = true;
    w.RemoveTemporary();
    throw;
  }
  w.closed = true;
}

std::uint64_t McapWriter::message_count() const { return impl_->message_count; }
std::uint64_t McapWriter::bytes_written() const { return impl_->offset; }
const std::filesystem::path& McapWriter::path() const { return impl_->path; }

}  // namespace sextant::record
