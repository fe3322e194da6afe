// Approximate k-nearest-neighbour search in a DescriptorForest: one descent per tree, then the
// most promising branches left behind, nearest bound first (best-bin-first), until `checks` rows
// have been compared. Allocates nothing per query.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "sextant/map/descriptor_forest.h"

namespace sextant {

class ForestSearch {
 public:
  static constexpr int kMaxNeighbours = 3;

  ForestSearch(const DescriptorForest& forest, const std::uint8_t* descriptors,
               std::size_t num_rows);

  // The `k` (<= kMaxNeighbours) rows nearest to `query` by squared L2, nearest first, into
  // rows[] and distances[]; returns how many were found (fewer only in a tiny map).
  int Search(const std::uint8_t* query, int k, int checks, std::uint32_t* rows,
             std::int32_t* distances);

 private:
  struct Branch {
    std::int32_t bound;  // a lower bound (approximate, as in FLANN) of the squared distance
    std::uint32_t node;
  };
  void Descend(std::uint32_t node, std::int32_t bound, const std::uint8_t* query);
  void Consider(std::uint32_t row, const std::uint8_t* query);

  const DescriptorForest& forest_;
  const std::uint8_t* descriptors_;
  std::vector<Branch> heap_;         // min-heap on bound; fixed capacity
  std::vector<std::uint32_t> seen_;  // per row: the query that compared it last
  std::uint32_t query_stamp_ = 0;
  // The current query's state.
  int k_ = 2, checked_ = 0, found_ = 0;
  std::uint32_t best_rows_[kMaxNeighbours] = {};
  std::int32_t best_distances_[kMaxNeighbours] = {};
};

}  // namespace sextant
