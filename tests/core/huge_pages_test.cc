// Huge-page advice changes speed only: contents, sizes and odd ranges behave as without it.
#include "sextant/core/huge_pages.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

namespace sextant {
namespace {

TEST(HugePages, ResizeGivesValueInitialisedElementsOfAnySize) {
  for (const std::size_t n :
       {std::size_t{0}, std::size_t{1}, std::size_t{3} << 20, (std::size_t{9} << 20) + 7}) {
    std::vector<std::uint32_t> v;
    ResizeWithHugePages(&v, n);
    ASSERT_EQ(v.size(), n);
    for (std::size_t i = 0; i < n; i += 4099) ASSERT_EQ(v[i], 0u) << i;
    if (n > 0) {
      EXPECT_EQ(v.back(), 0u);
    }
  }
}

TEST(HugePages, AdviceOnNullSmallAndUnalignedRangesIsHarmless) {
  AdviseHugePages(nullptr, std::size_t{64} << 20);
  std::vector<char> small(100, 'x');
  AdviseHugePages(small.data(), small.size());
  std::vector<char> big((std::size_t{8} << 20) + 3, 'y');
  AdviseHugePages(big.data() + 1, big.size() - 1);  // neither end on a 2 MiB boundary
  EXPECT_EQ(small[99], 'x');
  EXPECT_EQ(big.front(), 'y');
  EXPECT_EQ(big.back(), 'y');
}

// An advised 16 MiB region touched afterwards gets huge pages where the kernel allows them on
// madvise (Debian's default mode), and none where THP is off: the advice reaches the kernel.
TEST(HugePages, AdvisedMemoryGetsHugePagesWhereTheKernelAllowsThem) {
  std::ifstream mode_file("/sys/kernel/mm/transparent_hugepage/enabled");
  std::string mode;
  std::getline(mode_file, mode);
  ASSERT_FALSE(mode.empty()) << "cannot read the THP mode";
  const bool thp_off = mode.find("[never]") != std::string::npos;
  std::vector<char> v;
  ResizeWithHugePages(&v, std::size_t{16} << 20);
  std::ifstream smaps("/proc/self/smaps");
  // Inside the advised part: madvise splits the mapping at the 2 MiB boundaries.
  const auto begin = reinterpret_cast<std::uintptr_t>(v.data()) + (std::uintptr_t{6} << 20);
  std::string line;
  bool in_region = false;
  long huge_kib = -1;
  while (std::getline(smaps, line)) {
    std::uintptr_t lo = 0, hi = 0;
    if (std::sscanf(line.c_str(), "%lx-%lx", &lo, &hi) == 2 && line.find(':') > line.find('-')) {
      in_region = lo <= begin && begin < hi;
      continue;
    }
    if (in_region && line.rfind("AnonHugePages:", 0) == 0) {
      huge_kib = std::stol(line.substr(14));
      break;
    }
  }
  ASSERT_GE(huge_kib, 0) << "the advised region is not in /proc/self/smaps";
  if (thp_off) {
    EXPECT_EQ(huge_kib, 0) << mode;
  } else {
    EXPECT_GT(huge_kib, 0) << "no huge page in the advised region (THP mode: " << mode << ")";
  }
}

}  // namespace
}  // namespace sextant
