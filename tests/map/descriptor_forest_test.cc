#include "sextant/map/descriptor_forest.h"

#include <gtest/gtest.h>
#include <xxhash.h>

#include <cstring>
#include <random>

#include "sextant/core/error.h"
#include "sextant/features/features.h"
#include "sextant/map/map_file.h"

namespace sextant {
namespace {

std::vector<std::uint8_t> RandomRows(std::size_t rows, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> byte(0, 255);
  std::vector<std::uint8_t> d(rows * kDescriptorSize);
  for (std::uint8_t& v : d) v = static_cast<std::uint8_t>(byte(rng));
  return d;
}

TEST(DescriptorForestTest, EveryTreeHoldsEveryRowOnceInSmallLeaves) {
  constexpr std::size_t kRows = 3000;
  std::vector<std::uint8_t> d = RandomRows(kRows, 5);
  // 40 identical rows: no split can part them, so they share one leaf larger than leaf_size.
  for (std::size_t r = 1; r < 40; ++r) {
    std::memcpy(&d[r * kDescriptorSize], &d[0], kDescriptorSize);
  }
  ForestOptions options;
  options.trees = 3;
  options.leaf_size = 8;
  const DescriptorForest forest = BuildDescriptorForest(d.data(), kRows, options);
  ASSERT_EQ(forest.trees(), 3u);
  EXPECT_EQ(forest.Validate(kRows), "");
  int oversized = 0;
  for (const ForestNode& n : forest.nodes) {
    if (n.count <= static_cast<std::uint32_t>(options.leaf_size)) continue;
    ++oversized;
    for (std::uint32_t r = n.first; r < n.first + n.count; ++r) {
      EXPECT_EQ(std::memcmp(&d[forest.rows[r] * kDescriptorSize], &d[0], kDescriptorSize), 0)
          << "a large leaf holds rows that a split could have parted";
    }
  }
  EXPECT_EQ(oversized, 3);  // the identical rows, once per tree
  // Seeded: the same options give the same forest.
  const DescriptorForest again = BuildDescriptorForest(d.data(), kRows, options);
  EXPECT_EQ(again.rows, forest.rows);
  EXPECT_EQ(again.roots, forest.roots);
}

TEST(DescriptorForestTest, ValidateFindsWhatWouldMisleadASearch) {
  constexpr std::size_t kRows = 500;
  const std::vector<std::uint8_t> d = RandomRows(kRows, 6);
  const DescriptorForest good = BuildDescriptorForest(d.data(), kRows, ForestOptions{});
  ASSERT_EQ(good.Validate(kRows), "");
  EXPECT_NE(good.Validate(kRows + 1), "");  // for another map
  DescriptorForest loop = good;
  loop.nodes[loop.roots[0]].first = loop.roots[0];  // its own child: a search would not end
  EXPECT_NE(loop.Validate(kRows), "");
  DescriptorForest twice = good;
  twice.rows[1] = twice.rows[0];
  EXPECT_NE(twice.Validate(kRows), "");
  DescriptorForest beyond = good;
  beyond.roots[1] = static_cast<std::uint32_t>(beyond.nodes.size());
  EXPECT_NE(beyond.Validate(kRows), "");
  ForestOptions bad;
  bad.trees = 0;
  EXPECT_THROW(bad.Check(), InputError);
}

KeypointMap MapOfRows(std::size_t rows) {
  KeypointMap map;
  map.extractor = {"sextant-sift", "1", "x"};
  map.images.push_back({"a", {CameraModel::kPinhole, 10, 10, 5, 5, 5, 5}, {}});
  map.descriptors = RandomRows(rows, 8);
  map.descriptor_offsets = {0};
  map.observation_offsets = {0};
  for (std::size_t i = 0; i < rows; ++i) {
    map.positions.emplace_back(0, 0, 1);
    map.normals.emplace_back(0, 0, -1);
    map.num_visible.push_back(2);
    map.num_detected.push_back(2);
    map.descriptor_offsets.push_back(static_cast<std::uint32_t>(i + 1));
    map.observation_offsets.push_back(0);
  }
  map.forest = BuildDescriptorForest(map.descriptors.data(), rows, ForestOptions{});
  return map;
}

// The byte offset of section `tag`'s data in a serialized map.
std::size_t SectionOffset(const std::string& bytes, const char (&tag)[5]) {
  std::uint32_t sections = 0;
  std::memcpy(&sections, &bytes[12], 4);
  for (std::uint32_t i = 0; i < sections; ++i) {
    const std::size_t at = 24 + i * 24;
    if (std::memcmp(&bytes[at], tag, 4) != 0) continue;
    std::uint64_t offset = 0;
    std::memcpy(&offset, &bytes[at + 16], 8);
    return offset;
  }
  ADD_FAILURE() << "no section " << tag;
  return 0;
}

TEST(DescriptorForestTest, TheMapFileKeepsTheForestAndRefusesABrokenOne) {
  const KeypointMap map = MapOfRows(400);
  std::string bytes = SerializeMap(map);
  const KeypointMap read = DeserializeMap(bytes, "m.smap");
  EXPECT_EQ(read.forest.roots, map.forest.roots);
  EXPECT_EQ(read.forest.rows, map.forest.rows);
  ASSERT_EQ(read.forest.nodes.size(), map.forest.nodes.size());
  EXPECT_EQ(std::memcmp(read.forest.nodes.data(), map.forest.nodes.data(),
                        map.forest.nodes.size() * sizeof(ForestNode)),
            0);
  // A root node whose child index points past the nodes, with a valid checksum: only the
  // forest's own check stands between it and a search reading out of bounds.
  const std::size_t nodes = SectionOffset(bytes, "KDND");
  const std::uint32_t far = 1u << 30;
  std::memcpy(&bytes[nodes + map.forest.roots[0] * sizeof(ForestNode)], &far, 4);
  const std::uint64_t hash = XXH3_64bits(bytes.data(), bytes.size() - 8);
  std::memcpy(&bytes[bytes.size() - 8], &hash, 8);
  try {
    DeserializeMap(bytes, "m.smap");
    ADD_FAILURE() << "a broken forest was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("m.smap"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("forest node"), std::string::npos) << e.what();
  }
  // A map without a forest still reads (it is indexed when loaded).
  KeypointMap bare = map;
  bare.forest = {};
  EXPECT_TRUE(DeserializeMap(SerializeMap(bare), "bare.smap").forest.empty());
}

}  // namespace
}  // namespace sextant
