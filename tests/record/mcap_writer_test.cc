// McapWriter's bytes, read back here by a parser written from mcap.dev/spec (the Node test reads
// real recordings with @mcap/core): magic, record framing, offsets, CRCs and the error paths.
#include "sextant/record/mcap_writer.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <zlib.h>

#include <cstring>
#include <fstream>
#include <iterator>
#include <map>
#include <string>
#include <vector>

#include "sextant/core/error.h"
#include "sextant/testing/data.h"
#include "sextant/testing/disk_full.h"

namespace sextant::record {
namespace {

const std::string kMagic("\x89MCAP0\r\n", 8);

std::uint64_t Le(const std::string& b, std::size_t at, int n) {
  EXPECT_LE(at + n, b.size());
  std::uint64_t v = 0;
  for (int i = n - 1; i >= 0; --i) v = (v << 8) | static_cast<std::uint8_t>(b.at(at + i));
  return v;
}

std::uint32_t Crc(const std::string& b, std::size_t begin, std::size_t end) {
  return static_cast<std::uint32_t>(
      crc32(0, reinterpret_cast<const Bytef*>(b.data() + begin), static_cast<uInt>(end - begin)));
}

struct Record {
  std::uint8_t opcode;
  std::size_t offset;  // of the opcode
  std::size_t length;  // opcode, length and content
  std::string content;
};

// The records of b[begin, end), which must tile it exactly.
std::vector<Record> Records(const std::string& b, std::size_t begin, std::size_t end) {
  std::vector<Record> records;
  std::size_t at = begin;
  while (at < end) {
    const std::uint64_t n = Le(b, at + 1, 8);
    EXPECT_LE(at + 9 + n, end) << "record at " << at << " overruns";
    if (at + 9 + n > end) break;
    records.push_back({static_cast<std::uint8_t>(b[at]), at, 9 + n, b.substr(at + 9, n)});
    at += 9 + n;
  }
  EXPECT_EQ(at, end);
  return records;
}

std::string String(const std::string& b, std::size_t* at) {
  const std::size_t n = Le(b, *at, 4);
  std::string s = b.substr(*at + 4, n);
  *at += 4 + n;
  return s;
}

// The file's layout: Header and data records, the summary, the summary offsets and the Footer.
struct Layout {
  std::string bytes;
  std::vector<Record> data;  // after the Header, through Data End
  std::vector<Record> summary;
  std::vector<Record> summary_offsets;
  std::string profile, library;
};

Layout Parse(const std::filesystem::path& path) {
  Layout l;
  l.bytes = testing::ReadFile(path);
  const std::string& b = l.bytes;
  EXPECT_GE(b.size(), 8u + 9 + 8 + 9 + 20 + 8);
  if (b.size() < 8u + 9 + 8 + 9 + 20 + 8) return l;
  EXPECT_EQ(b.substr(0, 8), kMagic);
  EXPECT_EQ(b.substr(b.size() - 8), kMagic);
  // Footer: opcode 2, length 20, summary_start, summary_offset_start, summary_crc.
  const std::size_t footer = b.size() - 8 - 29;
  EXPECT_EQ(b[footer], 0x02);
  EXPECT_EQ(Le(b, footer + 1, 8), 20u);
  const std::size_t summary_start = Le(b, footer + 9, 8);
  const std::size_t summary_offset_start = Le(b, footer + 17, 8);
  EXPECT_EQ(Le(b, footer + 25, 4), Crc(b, summary_start, footer + 25)) << "summary CRC";

  EXPECT_EQ(b[8], 0x01);  // Header
  const std::size_t header_length = Le(b, 9, 8);
  std::size_t at = 17;
  l.profile = String(b, &at);
  l.library = String(b, &at);
  EXPECT_EQ(at, 17 + header_length);

  l.data = Records(b, at, summary_start);
  EXPECT_FALSE(l.data.empty());
  if (l.data.empty()) return l;
  const Record& data_end = l.data.back();
  EXPECT_EQ(data_end.opcode, 0x0F);
  EXPECT_EQ(data_end.content.size(), 4u);
  // As @mcap/core's writer: the data section CRC covers the file from its magic.
  EXPECT_EQ(Le(data_end.content, 0, 4), Crc(b, 0, data_end.offset)) << "data section CRC";
  l.summary = Records(b, summary_start, summary_offset_start);
  l.summary_offsets = Records(b, summary_offset_start, footer);
  return l;
}

std::vector<std::byte> Payload(const std::string& s) {
  std::vector<std::byte> v(s.size());
  std::memcpy(v.data(), s.data(), s.size());
  return v;
}

TEST(McapWriterTest, EmptyRecordingHasHeaderSummaryAndFooter) {
  testing::ScratchDir dir;
  McapWriter writer(dir / "empty.mcap");
  EXPECT_TRUE(std::filesystem::exists(dir / "empty.mcap.part"));
  EXPECT_FALSE(std::filesystem::exists(dir / "empty.mcap"));
  writer.Close();
  EXPECT_FALSE(std::filesystem::exists(dir / "empty.mcap.part"));
  const Layout l = Parse(dir / "empty.mcap");
  EXPECT_EQ(l.profile, "ros2");
  EXPECT_EQ(l.library.rfind("sextant ", 0), 0u) << l.library;
  ASSERT_EQ(l.data.size(), 1u);  // Data End only: no chunk without records
  ASSERT_EQ(l.summary.size(), 1u);
  EXPECT_EQ(l.summary[0].opcode, 0x0B);  // Statistics
  EXPECT_EQ(Le(l.summary[0].content, 0, 8), 0u);
  EXPECT_EQ(writer.bytes_written(), l.bytes.size());
}

TEST(McapWriterTest, ChunksAreIndexedAndCrcChecked) {
  testing::ScratchDir dir;
  McapWriterOptions options;
  options.chunk_size = 200;  // a few messages per chunk
  McapWriter writer(dir / "run.mcap", options);
  const std::uint16_t schema = writer.AddSchema("pkg/msg/A", "ros2msg", "int32 a\n");
  EXPECT_EQ(schema, 1);
  const std::uint16_t a = writer.AddChannel("/a", "cdr", schema, {{"offered_qos_profiles", ""}});
  const std::uint16_t b = writer.AddChannel("/b", "cdr", schema, {});
  EXPECT_EQ(a, 1);
  EXPECT_EQ(b, 2);
  std::map<std::uint64_t, std::string> sent;  // log time -> payload
  for (std::uint32_t i = 0; i < 20; ++i) {
    const std::string payload = "message " + std::to_string(i) + std::string(i, 'x');
    const std::uint64_t log_time = 1'000'000'000ull + 1000 * i;
    writer.WriteMessage(i % 3 == 0 ? b : a, i, log_time, log_time - 5, Payload(payload));
    sent[log_time] = payload;
  }
  EXPECT_EQ(writer.message_count(), 20u);
  writer.Close();

  const Layout l = Parse(dir / "run.mcap");
  const std::string& bytes = l.bytes;
  std::map<std::uint64_t, std::string> received;
  std::map<std::size_t, const Record*> chunks;  // by offset
  std::size_t message_indexes = 0;
  int schemas_seen = 0, channels_seen = 0;
  for (std::size_t i = 0; i + 1 < l.data.size(); ++i) {
    const Record& r = l.data[i];
    if (r.opcode == 0x07) {
      ++message_indexes;
      continue;
    }
    ASSERT_EQ(r.opcode, 0x06) << "only chunks and their message indexes in the data section";
    chunks[r.offset] = &r;
    const std::string& c = r.content;
    const std::uint64_t records_size = Le(c, 16, 8);
    const std::uint32_t crc = static_cast<std::uint32_t>(Le(c, 24, 4));
    std::size_t at = 28;
    EXPECT_EQ(String(c, &at), "");  // uncompressed
    EXPECT_EQ(Le(c, at, 8), records_size);
    const std::string records = c.substr(at + 8);
    ASSERT_EQ(records.size(), records_size);
    EXPECT_EQ(crc, Crc(records, 0, records.size()));
    for (const Record& inner : Records(records, 0, records.size())) {
      if (inner.opcode == 0x03) ++schemas_seen;
      if (inner.opcode == 0x04) ++channels_seen;
      if (inner.opcode != 0x05) continue;
      const std::uint64_t log_time = Le(inner.content, 6, 8);
      EXPECT_EQ(Le(inner.content, 14, 8), log_time - 5);  // publish time
      EXPECT_GE(log_time, Le(c, 0, 8));
      EXPECT_LE(log_time, Le(c, 8, 8));
      received[log_time] = inner.content.substr(22);
    }
  }
  EXPECT_EQ(received, sent);
  EXPECT_EQ(schemas_seen, 1);
  EXPECT_EQ(channels_seen, 2);
  EXPECT_GT(chunks.size(), 3u);

  // Summary: Schema, Channels, Statistics, Chunk Indexes, each group with its Summary Offset.
  std::map<std::uint8_t, std::pair<std::size_t, std::size_t>> groups;  // opcode -> start, length
  for (const Record& r : l.summary) {
    auto [it, fresh] = groups.try_emplace(r.opcode, r.offset, 0);
    EXPECT_EQ(it->second.first + it->second.second, r.offset) << "opcode groups not contiguous";
    it->second.second += r.length;
  }
  ASSERT_EQ(l.summary_offsets.size(), groups.size());
  for (const Record& r : l.summary_offsets) {
    ASSERT_EQ(r.opcode, 0x0E);
    const auto opcode = static_cast<std::uint8_t>(r.content[0]);
    ASSERT_EQ(groups.count(opcode), 1u);
    EXPECT_EQ(Le(r.content, 1, 8), groups[opcode].first);
    EXPECT_EQ(Le(r.content, 9, 8), groups[opcode].second);
  }
  std::size_t indexed_messages = 0;
  std::size_t chunk_indexes = 0;
  for (const Record& r : l.summary) {
    if (r.opcode == 0x0B) {
      EXPECT_EQ(Le(r.content, 0, 8), 20u);                      // messages
      EXPECT_EQ(Le(r.content, 8, 2), 1u);                       // schemas
      EXPECT_EQ(Le(r.content, 10, 4), 2u);                      // channels
      EXPECT_EQ(Le(r.content, 22, 4), chunks.size());           // chunks
      EXPECT_EQ(Le(r.content, 26, 8), 1'000'000'000u);          // start
      EXPECT_EQ(Le(r.content, 34, 8), 1'000'000'000u + 19000);  // end
    }
    if (r.opcode != 0x08) continue;
    ++chunk_indexes;
    const std::string& c = r.content;
    const std::size_t chunk_offset = Le(c, 16, 8);
    ASSERT_EQ(chunks.count(chunk_offset), 1u);
    const Record& chunk = *chunks[chunk_offset];
    EXPECT_EQ(Le(c, 24, 8), chunk.length);
    const std::size_t records_start = chunk.offset + 9 + 28 + 4 + 8;  // uncompressed: no name
    std::size_t at = 32;
    const std::size_t map_length = Le(c, at, 4);
    std::size_t entry = at + 4;
    at += 4 + map_length;
    std::size_t index_bytes = 0;
    for (; entry < at; entry += 10) {
      const std::size_t index_offset = Le(c, entry + 2, 8);
      ASSERT_EQ(bytes[index_offset], 0x07);
      const std::size_t length = Le(bytes, index_offset + 1, 8);
      index_bytes += 9 + length;
      EXPECT_EQ(Le(bytes, index_offset + 9, 2), Le(c, entry, 2));  // channel id
      const std::size_t n = Le(bytes, index_offset + 11, 4) / 16;
      for (std::size_t k = 0; k < n; ++k) {
        const std::size_t e = index_offset + 15 + 16 * k;
        const std::size_t message = records_start + Le(bytes, e + 8, 8);
        ASSERT_EQ(bytes[message], 0x05);
        EXPECT_EQ(Le(bytes, message + 9, 2), Le(c, entry, 2));
        EXPECT_EQ(Le(bytes, message + 15, 8), Le(bytes, e, 8));  // log time
        ++indexed_messages;
      }
    }
    EXPECT_EQ(Le(c, at, 8), index_bytes);  // message_index_length
    EXPECT_EQ(bytes.substr(chunk.offset + chunk.length, 1), "\x07");
  }
  EXPECT_EQ(chunk_indexes, chunks.size());
  EXPECT_EQ(indexed_messages, 20u);
  EXPECT_GE(message_indexes, chunks.size());
}

TEST(McapWriterTest, UnwritableFolderIsAnIoErrorNamingThePath) {
  testing::ScratchDir dir;
  const std::filesystem::path path = dir / "missing/run.mcap";
  try {
    McapWriter writer(path);
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
  }
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}

TEST(McapWriterTest, AbandonedRecordingLeavesNothingAndKeepsTheOldTarget) {
  testing::ScratchDir dir;
  testing::WriteText(dir / "run.mcap", "an older recording");
  {
    McapWriter writer(dir / "run.mcap");
    const std::uint16_t channel = writer.AddChannel("/a", "cdr", 0, {});
    writer.WriteMessage(channel, 0, 1, 1, Payload("abc"));
  }  // never closed: an error or a signal on the way
  EXPECT_FALSE(std::filesystem::exists(dir / "run.mcap.part"));
  EXPECT_EQ(testing::ReadFile(dir / "run.mcap"), "an older recording");
}

TEST(McapWriterTest, UnknownIdsAreInputErrors) {
  testing::ScratchDir dir;
  McapWriter writer(dir / "run.mcap");
  EXPECT_THROW(writer.AddChannel("/a", "cdr", 3, {}), InputError);
  EXPECT_THROW(writer.WriteMessage(1, 0, 0, 0, {}), InputError);
}

// A full disk, as the file size limit makes it: write() fails (EFBIG), the error names the
// target, and neither the target nor the temporary file is left.
TEST(McapWriterTest, DiskErrorIsAnIoErrorAndLeavesNothing) {
  testing::ScratchDir dir;
  const std::filesystem::path path = dir / "full.mcap";
  testing::FileSizeLimit disk_full(4096);
  std::string error;
  try {
    McapWriterOptions options;
    options.chunk_size = 1000;
    McapWriter writer(path, options);
    const std::uint16_t channel = writer.AddChannel("/a", "cdr", 0, {});
    for (int i = 0; i < 100; ++i)
      writer.WriteMessage(channel, 0, 1, 1, Payload(std::string(100, 'x')));
    writer.Close();
  } catch (const IoError& e) {
    error = e.what();
  }
  disk_full.Lift();
  EXPECT_NE(error.find(path.string()), std::string::npos) << error;
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}

TEST(McapWriterOptionsTest, ZeroChunkSizeIsRefused) {
  McapWriterOptions options;
  options.chunk_size = 0;
  EXPECT_THROW(options.Check(), InputError);
}

}  // namespace
}  // namespace sextant::record
