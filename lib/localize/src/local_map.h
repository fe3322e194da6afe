// The keypoints that a predicted view can see, taken from the training views nearest to it (the
// local map of keyframe-based trackers): guided matching then costs the same in a map of any
// size, and keypoints behind walls, which the training views did not see, do not compete.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "sextant/core/rigid3.h"
#include "sextant/map/keypoint_map.h"

namespace sextant {

class LocalMap {
 public:
  // Builds the view -> keypoints lists from the map's observations. Selections stop at `budget`
  // keypoints.
  LocalMap(const KeypointMap& map, std::size_t budget);

  // Whether Select() narrows anything: the map has more keypoints than the budget and training
  // views that observed them.
  bool active() const { return active_; }

  // The keypoints observed by the training views nearest to the predicted view, nearest view
  // first, each once, at most `budget`; keypoints no view observed come first. Allocates nothing.
  void Select(const Rigid3& predicted_cam_from_world, std::vector<std::uint32_t>* keypoints);

  std::size_t budget() const { return budget_; }

 private:
  struct View {
    Eigen::Vector3d centre;
    Eigen::Vector3d axis;  // the optical axis, world frame
    double depth = 0;      // median depth of the keypoints it observed
  };

  std::size_t budget_;
  bool active_ = false;
  std::vector<View> views_;
  std::vector<std::uint32_t> view_start_, view_keypoints_;  // CSR: view -> keypoints
  std::vector<std::uint32_t> unobserved_;
  std::vector<std::pair<double, std::uint32_t>> order_;  // (distance, view), reused
  std::vector<std::uint32_t> taken_;                     // per keypoint: the selection it joined
  std::uint32_t selection_ = 0;
};

}  // namespace sextant
