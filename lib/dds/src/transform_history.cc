#include "transform_history.h"

namespace sextant::dds::internal {

void TransformHistory::Add(std::int64_t stamp_ns, const Rigid3& transform) {
  if (size_ > 0 && stamp_ns < entries_[newest_].stamp_ns) return;
  if (size_ > 0 && stamp_ns == entries_[newest_].stamp_ns) {
    entries_[newest_].transform = transform;  // a repeated stamp replaces, not duplicates
    return;
  }
  newest_ = (newest_ + 1) % kCapacity;
  entries_[newest_] = {stamp_ns, transform};
  if (size_ < kCapacity) ++size_;
}

std::optional<Rigid3> TransformHistory::Lookup(std::int64_t stamp_ns,
                                               std::int64_t max_extrapolation_ns) const {
  if (size_ == 0 || stamp_ns < At(0).stamp_ns) return std::nullopt;
  const Entry& newest = entries_[newest_];
  if (stamp_ns >= newest.stamp_ns) {
    if (stamp_ns - newest.stamp_ns > max_extrapolation_ns) return std::nullopt;
    return newest.transform;
  }
  // The first entry after stamp_ns; there is one, and one before it (stamp_ns >= the oldest).
  std::size_t after = 1;
  while (At(after).stamp_ns <= stamp_ns) ++after;
  const Entry& a = At(after - 1);
  const Entry& b = At(after);
  const double s =
      static_cast<double>(stamp_ns - a.stamp_ns) / static_cast<double>(b.stamp_ns - a.stamp_ns);
  Rigid3 r;
  r.rotation = a.transform.rotation.slerp(s, b.transform.rotation);
  r.translation = (1 - s) * a.transform.translation + s * b.transform.translation;
  return r;
}

}  // namespace sextant::dds::internal
