#include "descriptor_aggregation.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "sextant/map_builder/builder.h"

namespace sextant {
namespace {

double SquaredDistance(const std::uint8_t* a, const std::uint8_t* b) {
  int sum = 0;
  for (int d = 0; d < kDescriptorSize; ++d) {
    const int diff = a[d] - b[d];
    sum += diff * diff;
  }
  return sum;
}

double SquaredDistance(const std::uint8_t* a, const std::array<double, kDescriptorSize>& b) {
  double sum = 0;
  for (int d = 0; d < kDescriptorSize; ++d) {
    const double diff = a[d] - b[static_cast<std::size_t>(d)];
    sum += diff * diff;
  }
  return sum;
}

}  // namespace

std::vector<std::uint8_t> AggregateDescriptors(const std::vector<std::uint8_t>& rows,
                                               DescriptorAggregation aggregation) {
  const std::size_t n = rows.size() / kDescriptorSize;
  if (n == 0 || aggregation == DescriptorAggregation::kAll) return rows;
  if (aggregation == DescriptorAggregation::kMedoid) {
    std::size_t best = 0;
    double best_sum = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < n; ++i) {
      double sum = 0;
      for (std::size_t j = 0; j < n; ++j) {
        sum += std::sqrt(SquaredDistance(&rows[i * kDescriptorSize], &rows[j * kDescriptorSize]));
      }
      if (sum < best_sum) best_sum = sum, best = i;
    }
    return {rows.begin() + static_cast<std::ptrdiff_t>(best * kDescriptorSize),
            rows.begin() + static_cast<std::ptrdiff_t>((best + 1) * kDescriptorSize)};
  }
  std::array<double, kDescriptorSize> mean{};
  for (std::size_t i = 0; i < n; ++i) {
    for (int d = 0; d < kDescriptorSize; ++d)
      mean[static_cast<std::size_t>(d)] += rows[i * kDescriptorSize + static_cast<std::size_t>(d)];
  }
  double scale = 1.0 / static_cast<double>(n);
  if (aggregation == DescriptorAggregation::kRenormalizedMean) {
    // Averaging shrinks the norm (the 2D descriptors point in different directions); restore
    // the byte scale of a SIFT descriptor, whose L2 norm is 512.
    double norm = 0;
    for (double v : mean) norm += v * v;
    norm = std::sqrt(norm);
    scale = norm > 0 ? 512.0 / norm : 0.0;
  }
  std::vector<std::uint8_t> out(kDescriptorSize);
  for (int d = 0; d < kDescriptorSize; ++d) {
    const double v = std::round(mean[static_cast<std::size_t>(d)] * scale);
    out[static_cast<std::size_t>(d)] = static_cast<std::uint8_t>(std::clamp(v, 0.0, 255.0));
  }
  return out;
}

void ChooseConsistentCandidates(const std::vector<const Correspondence*>& views,
                                std::vector<std::uint8_t>* rows,
                                std::vector<KeypointObservation>* observations) {
  std::array<double, kDescriptorSize> reference{};
  int single = 0;
  for (const Correspondence* c : views) {
    if (c->candidate_obs.size() != 1) continue;
    for (int d = 0; d < kDescriptorSize; ++d)
      reference[static_cast<std::size_t>(d)] += c->candidates[static_cast<std::size_t>(d)];
    ++single;
  }
  if (single > 0) {
    for (double& v : reference) v /= single;
  } else {
    for (int d = 0; d < kDescriptorSize; ++d)
      reference[static_cast<std::size_t>(d)] = views[0]->candidates[static_cast<std::size_t>(d)];
  }
  for (const Correspondence* c : views) {
    std::size_t best = 0;
    double best_d2 = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < c->candidate_obs.size(); ++k) {
      const double d2 = SquaredDistance(&c->candidates[k * kDescriptorSize], reference);
      if (d2 < best_d2) best_d2 = d2, best = k;
    }
    rows->insert(rows->end(),
                 c->candidates.begin() + static_cast<std::ptrdiff_t>(best * kDescriptorSize),
                 c->candidates.begin() + static_cast<std::ptrdiff_t>((best + 1) * kDescriptorSize));
    observations->push_back(c->candidate_obs[best]);
  }
}

}  // namespace sextant
