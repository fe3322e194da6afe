// Order statistics of measured samples, one definition for the tools, reports and benches.
#pragma once

#include <vector>

namespace sextant {

// The middle value; the mean of the two middle ones for an even count. NaN when empty.
double Median(std::vector<double> values);

// The nearest-rank percentile (0..100): the value at index floor(percent / 100 * n), the largest
// for 100. 0 when empty, so a run with no sample prints 0 rather than failing.
double Percentile(std::vector<double> values, double percent);

}  // namespace sextant
