// The last odometry transforms (odom -> base) with their stamps, to look one up at a camera
// frame's capture time. A fixed ring: adding and looking up allocate nothing.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>

#include "sextant/core/rigid3.h"

namespace sextant::dds::internal {

class TransformHistory {
 public:
  static constexpr std::size_t kCapacity = 64;

  // A transform at `stamp_ns`; one older than the newest is ignored (odometry comes in order,
  // and a replayed or restarted source must not mix clocks).
  void Add(std::int64_t stamp_ns, const Rigid3& transform);
  // The transform at `stamp_ns`: interpolated between the two around it (slerp), or the newest
  // when `stamp_ns` is at most `max_extrapolation_ns` after it (odometry lags the camera by a
  // message or two); nothing before the oldest, after that margin, or when empty.
  std::optional<Rigid3> Lookup(std::int64_t stamp_ns, std::int64_t max_extrapolation_ns) const;
  std::size_t size() const { return size_; }
  void Clear() { size_ = 0; }

 private:
  struct Entry {
    std::int64_t stamp_ns = 0;
    Rigid3 transform;
  };
  const Entry& At(std::size_t i) const {  // 0: the oldest
    return entries_[(newest_ + kCapacity + 1 - size_ + i) % kCapacity];
  }
  std::array<Entry, kCapacity> entries_{};
  std::size_t newest_ = kCapacity - 1;
  std::size_t size_ = 0;
};

}  // namespace sextant::dds::internal
