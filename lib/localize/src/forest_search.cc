#include "forest_search.h"

#include "descriptor_distance.h"

#include <algorithm>
#include <limits>
#include <queue>

#include "sextant/features/features.h"

namespace sextant {
namespace {

constexpr std::size_t kHeapCapacity = 8192;  // branches kept; beyond it the farthest are lost

bool FartherBound(const auto& a, const auto& b) { return a.bound > b.bound; }

}  // namespace

ForestSearch::ForestSearch(const DescriptorForest& forest, const std::uint8_t* descriptors,
                           std::size_t num_rows)
    : forest_(forest), descriptors_(descriptors), seen_(num_rows, 0) {
  heap_.reserve(kHeapCapacity);
}

int ForestSearch::Search(const std::uint8_t* query, int k, int checks, std::uint32_t* rows,
                         std::int32_t* distances) {
  k_ = std::clamp(k, 1, kMaxNeighbours);
  checked_ = found_ = 0;
  if (++query_stamp_ == 0) {  // wrapped: forget every old mark
    std::fill(seen_.begin(), seen_.end(), 0);
    query_stamp_ = 1;
  }
  heap_.clear();
  for (const std::uint32_t root : forest_.roots) Descend(root, 0, query);
  while (!heap_.empty() && (checked_ < checks || found_ < k_)) {
    std::pop_heap(heap_.begin(), heap_.end(), FartherBound<Branch, Branch>);
    const Branch branch = heap_.back();
    heap_.pop_back();
    if (found_ == k_ && branch.bound >= best_distances_[k_ - 1]) break;  // none can be nearer
    Descend(branch.node, branch.bound, query);
  }
  std::copy_n(best_rows_, found_, rows);
  std::copy_n(best_distances_, found_, distances);
  return found_;
}

void ForestSearch::Descend(std::uint32_t node, std::int32_t bound, const std::uint8_t* query) {
  while (true) {
    const ForestNode& n = forest_.nodes[node];
    if (n.count > 0) {
      for (std::uint32_t r = n.first; r < n.first + n.count; ++r) Consider(forest_.rows[r], query);
      return;
    }
    const int value = query[n.dim];
    const bool left = value <= n.threshold;
    // The other side starts one step across the threshold.
    const std::int32_t gap = left ? n.threshold + 1 - value : value - n.threshold;
    const std::int32_t other_bound = bound + gap * gap;
    if (heap_.size() < heap_.capacity() && (found_ < k_ || other_bound < best_distances_[k_ - 1])) {
      heap_.push_back({other_bound, left ? n.first + 1 : n.first});
      std::push_heap(heap_.begin(), heap_.end(), FartherBound<Branch, Branch>);
    }
    node = left ? n.first : n.first + 1;
  }
}

void ForestSearch::Consider(std::uint32_t row, const std::uint8_t* query) {
  if (seen_[row] == query_stamp_) return;  // reached through another tree
  seen_[row] = query_stamp_;
  ++checked_;
  const std::int32_t d2 =
      SquaredDistance(query, descriptors_ + static_cast<std::size_t>(row) * kDescriptorSize);
  if (found_ == k_ && d2 >= best_distances_[k_ - 1]) return;
  int at = found_ < k_ ? found_++ : k_ - 1;
  while (at > 0 && best_distances_[at - 1] > d2) {
    best_distances_[at] = best_distances_[at - 1];
    best_rows_[at] = best_rows_[at - 1];
    --at;
  }
  best_distances_[at] = d2;
  best_rows_[at] = row;
}

}  // namespace sextant
