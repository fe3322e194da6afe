#include "local_map.h"

#include <algorithm>

namespace sextant {

LocalMap::LocalMap(const KeypointMap& map, std::size_t budget) : budget_(budget) {
  const std::size_t num_views = map.images.size();
  if (budget == 0 || map.size() <= budget || num_views == 0) return;
  // CSR by view: count, prefix-sum, fill.
  view_start_.assign(num_views + 1, 0);
  for (const KeypointObservation& o : map.observations) view_start_[o.image_index + 1]++;
  for (std::size_t v = 0; v < num_views; ++v) view_start_[v + 1] += view_start_[v];
  if (view_start_.back() == 0) return;
  std::vector<std::uint32_t> fill(view_start_.begin(), view_start_.end() - 1);
  view_keypoints_.resize(view_start_.back());
  for (std::size_t i = 0; i < map.size(); ++i) {
    const std::uint32_t first = map.observation_offsets[i], last = map.observation_offsets[i + 1];
    if (first == last) unobserved_.push_back(static_cast<std::uint32_t>(i));
    for (std::uint32_t o = first; o < last; ++o) {
      view_keypoints_[fill[map.observations[o].image_index]++] = static_cast<std::uint32_t>(i);
    }
  }
  views_.resize(num_views);
  std::vector<double> depths;
  for (std::size_t v = 0; v < num_views; ++v) {
    const Rigid3& pose = map.images[v].cam_from_world;
    View& view = views_[v];
    view.centre = pose.Centre();
    view.axis = pose.rotation.conjugate() * Eigen::Vector3d::UnitZ();
    depths.clear();
    for (std::uint32_t k = view_start_[v]; k < view_start_[v + 1]; ++k) {
      depths.push_back((pose * map.positions[view_keypoints_[k]]).z());
    }
    if (!depths.empty()) {
      std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
      view.depth = std::max(depths[depths.size() / 2], 0.0);
    }
  }
  order_.reserve(num_views);
  taken_.assign(map.size(), 0);
  active_ = true;
}

void LocalMap::Select(const Rigid3& predicted, std::vector<std::uint32_t>* keypoints) {
  keypoints->clear();
  if (!active_) return;
  if (++selection_ == 0) {  // wrapped: no keypoint may look taken by an old selection
    std::fill(taken_.begin(), taken_.end(), 0);
    selection_ = 1;
  }
  // A view is near when both its centre and the point it looks at (at its own scene depth) are
  // near the prediction's: one distance in metres for position and direction alike.
  const Eigen::Vector3d centre = predicted.Centre();
  const Eigen::Vector3d axis = predicted.rotation.conjugate() * Eigen::Vector3d::UnitZ();
  order_.clear();
  for (std::size_t v = 0; v < views_.size(); ++v) {
    if (view_start_[v] == view_start_[v + 1]) continue;
    const View& view = views_[v];
    const Eigen::Vector3d offset = centre - view.centre;
    const double distance = offset.norm() + (offset + view.depth * (axis - view.axis)).norm();
    order_.emplace_back(distance, static_cast<std::uint32_t>(v));
  }
  std::sort(order_.begin(), order_.end());
  auto take = [&](std::uint32_t keypoint) {
    if (taken_[keypoint] == selection_) return;
    taken_[keypoint] = selection_;
    keypoints->push_back(keypoint);
  };
  for (const std::uint32_t k : unobserved_) {
    if (keypoints->size() >= budget_) return;
    take(k);
  }
  for (const auto& [distance, v] : order_) {
    for (std::uint32_t k = view_start_[v]; k < view_start_[v + 1]; ++k) {
      if (keypoints->size() >= budget_) return;
      take(view_keypoints_[k]);
    }
  }
}

}  // namespace sextant
