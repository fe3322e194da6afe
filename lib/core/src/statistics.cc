#include "sextant/core/statistics.h"

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace sextant {

double Median(std::vector<double> values) {
  if (values.empty()) return NAN;
  std::sort(values.begin(), values.end());
  const std::size_t n = values.size();
  return n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

double Percentile(std::vector<double> values, double percent) {
  if (values.empty()) return 0;
  const std::size_t rank =
      std::min(values.size() - 1,
               static_cast<std::size_t>(percent / 100 * static_cast<double>(values.size())));
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(rank),
                   values.end());
  return values[rank];
}

}  // namespace sextant
