#include "sextant/map/descriptor_forest.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <numeric>
#include <random>
#include <utility>

#include "sextant/core/error.h"
#include "sextant/core/parallel.h"
#include "sextant/features/features.h"

namespace sextant {

void ForestOptions::Check() const {
  if (trees < 1 || trees > 32) {
    throw InputError(fmt::format("forest trees must be in [1, 32], got {}", trees));
  }
  if (leaf_size < 1 || leaf_size > 1024) {
    throw InputError(fmt::format("forest leaf_size must be in [1, 1024], got {}", leaf_size));
  }
}

std::string DescriptorForest::Validate(std::size_t num_rows) const {
  if (empty()) return nodes.empty() && rows.empty() ? "" : "a forest without trees";
  if (rows.size() != trees() * num_rows) {
    return fmt::format("the forest's {} trees hold {} rows, expected {}", trees(), rows.size(),
                       trees() * num_rows);
  }
  for (const std::uint32_t root : roots) {
    if (root >= nodes.size()) return fmt::format("forest root {} is not a node", root);
  }
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const ForestNode& n = nodes[i];
    if (n.count == 0) {
      if (n.first <= i || n.first + std::uint64_t{1} >= nodes.size()) {
        return fmt::format("forest node {} has children {} and {}", i, n.first, n.first + 1);
      }
      if (n.dim >= kDescriptorSize) return fmt::format("forest node {} splits on {}", i, n.dim);
    } else if (n.first + std::uint64_t{n.count} > rows.size()) {
      return fmt::format("forest leaf {} holds rows beyond the forest's", i);
    }
  }
  // Each tree's slice of `rows` is a permutation: every row indexed once.
  std::vector<std::uint32_t> seen(num_rows, 0);
  for (std::size_t t = 0; t < trees(); ++t) {
    for (std::size_t k = t * num_rows; k < (t + 1) * num_rows; ++k) {
      const std::uint32_t row = rows[k];
      if (row >= num_rows || seen[row] == t + 1) {
        return fmt::format("forest tree {} holds row {} twice or out of range", t, row);
      }
      seen[row] = static_cast<std::uint32_t>(t + 1);
    }
  }
  return {};
}

namespace {

constexpr std::size_t kSampleForMean = 100;  // FLANN's choice: the split needs only an estimate
constexpr int kTopDimensions = 5;            // the split dimension is drawn from these

// Builds one tree over its slice of the rows, into nodes of its own (indices from 0).
class TreeBuilder {
 public:
  TreeBuilder(const std::uint8_t* descriptors, const ForestOptions& options,
              std::vector<std::uint32_t>* rows, std::vector<ForestNode>* nodes)
      : descriptors_(descriptors), options_(options), rows_(rows), nodes_(nodes) {}

  // Over rows[begin, end) (the tree's slice), seeded; the root is node 0.
  void Build(std::size_t begin, std::size_t end, std::uint32_t seed) {
    std::mt19937 rng(seed);
    std::shuffle(rows_->begin() + static_cast<std::ptrdiff_t>(begin),
                 rows_->begin() + static_cast<std::ptrdiff_t>(end), rng);
    nodes_->emplace_back();
    const std::uint32_t root = 0;
    struct Pending {
      std::uint32_t node;
      std::size_t begin, end;
    };
    std::vector<Pending> stack = {{root, begin, end}};
    while (!stack.empty()) {
      const Pending p = stack.back();
      stack.pop_back();
      const std::size_t count = p.end - p.begin;
      std::uint8_t dim = 0, threshold = 0;
      if (count <= static_cast<std::size_t>(options_.leaf_size) ||
          !ChooseSplit(p.begin, p.end, rng, &dim, &threshold)) {
        (*nodes_)[p.node] = {static_cast<std::uint32_t>(p.begin), static_cast<std::uint32_t>(count),
                             0, 0, 0};
        continue;
      }
      std::uint32_t* first = rows_->data() + p.begin;
      std::uint32_t* middle = std::partition(first, rows_->data() + p.end, [&](std::uint32_t row) {
        return Byte(row, dim) <= threshold;
      });
      const auto left = static_cast<std::uint32_t>(nodes_->size());
      nodes_->emplace_back();
      nodes_->emplace_back();
      (*nodes_)[p.node] = {left, 0, dim, threshold, 0};
      const std::size_t split = p.begin + static_cast<std::size_t>(middle - first);
      stack.push_back({left, p.begin, split});
      stack.push_back({left + 1, split, p.end});
    }
  }

 private:
  std::uint8_t Byte(std::uint32_t row, int dim) const {
    return descriptors_[static_cast<std::size_t>(row) * kDescriptorSize + dim];
  }

  // A dimension of high variance (among a sample) and the sample's mean as the threshold. The
  // threshold stays within the sample's own range, so both sides get rows without a pass over
  // them all (each pass costs a cache miss per row). False when no dimension separates the rows
  // (they are all equal).
  bool ChooseSplit(std::size_t begin, std::size_t end, std::mt19937& rng, std::uint8_t* dim,
                   std::uint8_t* threshold) const {
    const std::uint32_t* rows = rows_->data();
    const std::size_t sample = std::min(end - begin, kSampleForMean);
    std::array<double, kDescriptorSize> sum{}, sum2{};
    std::array<std::uint8_t, kDescriptorSize> lo, hi;
    lo.fill(255);
    hi.fill(0);
    for (std::size_t k = begin; k < begin + sample; ++k) {
      const std::uint8_t* d = descriptors_ + static_cast<std::size_t>(rows[k]) * kDescriptorSize;
      for (int j = 0; j < kDescriptorSize; ++j) {
        sum[j] += d[j];
        sum2[j] += static_cast<double>(d[j]) * d[j];
        lo[j] = std::min(lo[j], d[j]);
        hi[j] = std::max(hi[j], d[j]);
      }
    }
    std::array<int, kDescriptorSize> order;
    std::iota(order.begin(), order.end(), 0);
    const double n = static_cast<double>(sample);
    auto variance = [&](int j) { return sum2[j] / n - (sum[j] / n) * (sum[j] / n); };
    std::partial_sort(order.begin(), order.begin() + kTopDimensions, order.end(),
                      [&](int a, int b) { return variance(a) > variance(b); });
    const int pick = std::uniform_int_distribution<int>(0, kTopDimensions - 1)(rng);
    std::swap(order[0], order[static_cast<std::size_t>(pick)]);
    auto split_at = [&](int j, std::uint8_t low, std::uint8_t high, double mean) {
      *dim = static_cast<std::uint8_t>(j);
      *threshold = static_cast<std::uint8_t>(
          std::clamp(static_cast<int>(mean), static_cast<int>(low), static_cast<int>(high) - 1));
    };
    // The drawn dimension first, then the others by variance.
    for (const int j : order) {
      if (lo[j] == hi[j]) continue;
      split_at(j, lo[j], hi[j], sum[j] / n);
      return true;
    }
    // The sample is all one row: look at every row.
    for (int j = 0; j < kDescriptorSize; ++j) {
      std::uint8_t low = 255, high = 0;
      for (std::size_t k = begin; k < end; ++k) {
        low = std::min(low, Byte(rows[k], j));
        high = std::max(high, Byte(rows[k], j));
      }
      if (low == high) continue;
      split_at(j, low, high, (low + high) / 2.0);
      return true;
    }
    return false;
  }

  const std::uint8_t* descriptors_;
  const ForestOptions& options_;
  std::vector<std::uint32_t>* rows_;
  std::vector<ForestNode>* nodes_;
};

}  // namespace

DescriptorForest BuildDescriptorForest(const std::uint8_t* descriptors, std::size_t num_rows,
                                       const ForestOptions& options) {
  options.Check();
  DescriptorForest forest;
  if (num_rows == 0) return forest;
  const auto trees = static_cast<std::size_t>(options.trees);
  forest.rows.resize(trees * num_rows);
  std::vector<std::vector<ForestNode>> nodes(trees);
  // The trees are independent: one per thread.
  ParallelFor(trees, [&](std::size_t t) {
    std::iota(forest.rows.begin() + static_cast<std::ptrdiff_t>(t * num_rows),
              forest.rows.begin() + static_cast<std::ptrdiff_t>((t + 1) * num_rows), 0u);
    TreeBuilder(descriptors, options, &forest.rows, &nodes[t])
        .Build(t * num_rows, (t + 1) * num_rows, options.seed + static_cast<std::uint32_t>(t));
  });
  // One array: each tree's child indices move by the nodes before it.
  std::size_t total = 0;
  for (const std::vector<ForestNode>& tree : nodes) total += tree.size();
  forest.nodes.reserve(total);
  for (std::vector<ForestNode>& tree : nodes) {
    const auto base = static_cast<std::uint32_t>(forest.nodes.size());
    forest.roots.push_back(base);
    for (ForestNode& n : tree) {
      if (n.count == 0) n.first += base;
      forest.nodes.push_back(n);
    }
    tree = {};
  }
  return forest;
}

}  // namespace sextant
