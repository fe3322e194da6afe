// Randomised KD-trees over a map's descriptor rows (Silpa-Anan and Hartley 2008, as in FLANN),
// on the bytes themselves and in flat arrays: the map file stores the forest, so a map of a
// million keypoints is indexed by reading it rather than by building for seconds, and no float
// copy of the descriptors is needed.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace sextant {

struct ForestNode {
  // Internal (count == 0): `first` is the left child, the right one is first + 1; a row goes
  // left when its byte at `dim` is at most `threshold`. Leaf: rows[first, first + count).
  std::uint32_t first = 0;
  std::uint32_t count = 0;
  std::uint8_t dim = 0;
  std::uint8_t threshold = 0;
  std::uint16_t reserved = 0;
};
static_assert(sizeof(ForestNode) == 12);

struct DescriptorForest {
  std::vector<std::uint32_t> roots;  // one node index per tree
  std::vector<ForestNode> nodes;     // a child's index is always above its parent's
  std::vector<std::uint32_t> rows;   // leaf buckets: each tree's permutation of the rows

  std::size_t trees() const { return roots.size(); }
  bool empty() const { return roots.empty(); }
  // Empty when the forest indexes `num_rows` descriptor rows soundly (every index in range,
  // children after parents, every row in every tree once), otherwise the first problem.
  std::string Validate(std::size_t num_rows) const;
};

struct ForestOptions {
  int trees = 4;
  int leaf_size = 8;  // rows per leaf at most (more only where the rows cannot be told apart)
  std::uint32_t seed = 1;

  void Check() const;  // throws InputError naming the field
};

// Builds the forest over `num_rows` rows of 128 bytes.
DescriptorForest BuildDescriptorForest(const std::uint8_t* descriptors, std::size_t num_rows,
                                       const ForestOptions& options);

}  // namespace sextant
