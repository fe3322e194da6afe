#include "sextant/features/keypoint_grid.h"

#include <limits>
#include <numeric>

namespace sextant {
namespace {

std::size_t CellCount(int width, int height, double cell_size, int* columns, int* rows) {
  *columns = static_cast<int>(width / cell_size) + 1;
  *rows = static_cast<int>(height / cell_size) + 1;
  return static_cast<std::size_t>(*columns) * static_cast<std::size_t>(*rows);
}

}  // namespace

void KeypointGrid::Reserve(std::size_t max_keypoints, int width, int height, double cell_size) {
  int columns = 0, rows = 0;
  cell_start_.reserve(CellCount(width, height, cell_size, &columns, &rows) + 1);
  items_.reserve(max_keypoints);
}

void KeypointGrid::Build(std::span<const Keypoint> keypoints, int width, int height,
                         double cell_size) {
  assert(cell_size > 0);
  cell_size_ = cell_size;
  const std::size_t cells = CellCount(width, height, cell_size, &columns_, &rows_);
  // Counting sort: counts, then their running sum (the end of each cell's run), then each item
  // placed just before its cell's end, walking backwards so that a cell keeps index order.
  // Afterwards cell_start_[c] is the start of cell c, and cell_start_[cells] the item count.
  cell_start_.assign(cells + 1, 0);
  for (const Keypoint& k : keypoints) ++cell_start_[CellOf(k.x, k.y)];
  std::partial_sum(cell_start_.begin(), cell_start_.end(), cell_start_.begin());
  items_.resize(keypoints.size());
  for (std::size_t i = keypoints.size(); i-- > 0;) {
    const Keypoint& k = keypoints[i];
    items_[--cell_start_[CellOf(k.x, k.y)]] = {k.x, k.y, static_cast<std::uint32_t>(i)};
  }
}

std::int32_t KeypointGrid::Nearest(double x, double y, double max_radius) const {
  std::int32_t best = -1;
  double best_d2 = std::numeric_limits<double>::infinity();
  ForEachWithin(x, y, max_radius, [&](std::uint32_t index, double d2) {
    const auto i = static_cast<std::int32_t>(index);
    if (d2 < best_d2 || (d2 == best_d2 && i < best)) {
      best_d2 = d2;
      best = i;
    }
  });
  return best;
}

}  // namespace sextant
