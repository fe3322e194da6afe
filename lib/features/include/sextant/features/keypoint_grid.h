// Keypoint positions on a uniform grid of square cells, for radius and nearest-keypoint queries
// in image space. The cells are stored in CSR form (per cell a run of items, positions copied in
// cell order), and Build reuses the storage of earlier builds: once the capacity suffices
// (Reserve), building and querying allocate nothing, so one grid serves every frame.
#pragma once

#include <cassert>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "sextant/features/features.h"

namespace sextant {

class KeypointGrid {
 public:
  KeypointGrid() = default;
  KeypointGrid(std::span<const Keypoint> keypoints, int width, int height, double cell_size) {
    Build(keypoints, width, height, cell_size);
  }

  // Sizes the storage for up to `max_keypoints` keypoints in a width x height image on cells of
  // `cell_size` pixels (a smaller cell size needs more cells).
  void Reserve(std::size_t max_keypoints, int width, int height, double cell_size);

  // Replaces the content with `keypoints` (pixels, Sextant convention) on cells of `cell_size`
  // pixels (> 0) covering a width x height image; keypoints outside it fall in the border cells.
  void Build(std::span<const Keypoint> keypoints, int width, int height, double cell_size);

  // Calls visit(index into the built keypoints, squared distance) for every keypoint whose
  // distance to (x, y) is at most `radius` (<= the cell size). The order is fixed (cells row by
  // row, then by index), so callers that keep the first of equals are reproducible.
  template <typename Visit>
  void ForEachWithin(double x, double y, double radius, Visit&& visit) const;

  // The keypoint nearest to (x, y) at a distance of at most `max_radius` (<= the cell size), the
  // lowest index on ties; -1 when there is none.
  std::int32_t Nearest(double x, double y, double max_radius) const;

  std::size_t size() const { return items_.size(); }
  double cell_size() const { return cell_size_; }

 private:
  struct Item {
    float x, y;
    std::uint32_t index;
  };
  // Cell coordinate of `t` (a position in cells), clamped to [0, count): compared as a double
  // first, so that a far-off or NaN position cannot overflow the conversion.
  static int Clamped(double t, int count) {
    if (!(t > 0)) return 0;
    if (t >= count - 1) return count - 1;
    return static_cast<int>(t);
  }
  // Pixel centres are at integers, so the image spans [-0.5, width - 0.5).
  int Column(double x) const { return Clamped((x + 0.5) / cell_size_, columns_); }
  int Row(double y) const { return Clamped((y + 0.5) / cell_size_, rows_); }
  std::size_t CellOf(double x, double y) const {
    return static_cast<std::size_t>(Row(y)) * static_cast<std::size_t>(columns_) +
           static_cast<std::size_t>(Column(x));
  }

  double cell_size_ = 1;
  int columns_ = 0, rows_ = 0;
  std::vector<std::uint32_t> cell_start_;  // cell c holds items [cell_start_[c], cell_start_[c+1])
  std::vector<Item> items_;
};

// Always inlined: in guided matching's per-keypoint loop an out-of-line copy keeps the visitor's
// running best in memory, ~6 % slower at 1280x720 (bench_localize_steps).
template <typename Visit>
[[gnu::always_inline]] inline void KeypointGrid::ForEachWithin(double x, double y, double radius,
                                                               Visit&& visit) const {
  // A keypoint within one cell size of (x, y) lies in its cell or in one of the eight around it.
  assert(radius <= cell_size_);
  if (items_.empty()) return;
  const int cx = Column(x), cy = Row(y);
  const double r2 = radius * radius;
  const int last_row = cy + 1 < rows_ ? cy + 1 : rows_ - 1;
  const int last_column = cx + 1 < columns_ ? cx + 1 : columns_ - 1;
  for (int gy = cy > 0 ? cy - 1 : 0; gy <= last_row; ++gy) {
    for (int gx = cx > 0 ? cx - 1 : 0; gx <= last_column; ++gx) {
      const std::size_t cell = static_cast<std::size_t>(gy) * static_cast<std::size_t>(columns_) +
                               static_cast<std::size_t>(gx);
      for (std::uint32_t b = cell_start_[cell]; b < cell_start_[cell + 1]; ++b) {
        const Item& item = items_[b];
        const double dx = item.x - x, dy = item.y - y;
        const double d2 = dx * dx + dy * dy;
        if (d2 <= r2) visit(item.index, d2);
      }
    }
  }
}

}  // namespace sextant
