// 2D-3D matching of query descriptors against a map's: randomised KD-trees over the descriptor
// bytes (the map file's own, or built on load) for large maps, exact search where it is cheap
// enough, k = 2 with Lowe's ratio test.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "sextant/core/camera.h"
#include "sextant/core/rigid3.h"
#include "sextant/features/features.h"
#include "sextant/features/keypoint_grid.h"
#include "sextant/map/keypoint_map.h"

namespace sextant {

class ForestSearch;
class LocalMap;

enum class MatcherIndex { kAuto, kExact, kKdTree };

struct MatcherOptions {
  MatcherIndex index = MatcherIndex::kAuto;
  // Auto picks exact search when map descriptors x query descriptors is at most this.
  double exact_max_pairs = 4e6;
  double ratio = 0.8;   // Lowe's test: nearest < ratio * second nearest (from another point)
  bool mutual = false;  // keep, per map keypoint, only the query nearest to it
  int kd_trees = 4;     // a map file's stored forest is used when it has this many trees
  int kd_checks = 32;   // descriptor rows compared per query by the KD-tree search
  // Guided matching: a map keypoint is compared only with the query keypoints within this many
  // pixels of its projection by the predicted pose.
  double guided_window_px = 30;
  // The ratio test of guided matching, against the other map keypoints whose projections fall
  // near the same query keypoint: the window already rules most wrong ones out, so it can be
  // looser than the whole map's. It keeps the matches of a blurred frame, whose descriptors are
  // farther from the map's sharp ones (docs/localization.md).
  double guided_ratio = 0.9;
  // Re-matching after a pose is found (Localizer): the map is projected with that pose and each
  // keypoint compared with the query keypoints this close, with this ratio; a pose found from a
  // fraction of the matches then refines on all that agree with it.
  double rematch_window_px = 6;
  double rematch_ratio = 0.9;
  // Guided matching in a map larger than this projects only this many keypoints: those seen by
  // the training views nearest to the predicted pose (0: always every keypoint).
  std::size_t guided_max_keypoints = 10000;
  // Guided matching and re-matching compare a map descriptor with a query keypoint only when the
  // keypoint's size is within this factor of the size the predicted pose gives the training
  // view's keypoint (its size there times its distance there over its distance now). The fine
  // keypoints of a map built on the doubled image then cost nothing to a tracker at full
  // resolution, which cannot see them (docs/localization.md). 0: every descriptor is compared.
  double guided_scale_factor = 2.0;
  // Guided matching and re-matching compare a map keypoint that keeps every view's descriptor
  // with the descriptors of only this many of its training views: those whose viewing direction
  // is nearest the predicted one. SIFT describes a point alike only within a few tens of degrees
  // of viewpoint, so the far views' rows seldom win, and each costs a comparison with every
  // query keypoint in the window (docs/localization.md). 0: every view's.
  int guided_views_per_keypoint = 3;
  static constexpr int kMaxGuidedViewsPerKeypoint = 32;

  void Check() const;  // throws InputError naming the field
};

struct Match2D3D {
  std::uint32_t query = 0;     // index into the query features
  std::uint32_t keypoint = 0;  // index into the map's keypoints
  float distance = 0;          // L2 between descriptors
};

class DescriptorMatcher {
 public:
  DescriptorMatcher(const KeypointMap& map, const MatcherOptions& options);
  ~DescriptorMatcher();
  DescriptorMatcher(const DescriptorMatcher&) = delete;
  DescriptorMatcher& operator=(const DescriptorMatcher&) = delete;

  // Matches every query descriptor against the whole map (global matching).
  void Match(const Features& query, std::vector<Match2D3D>* matches) const;
  bool UsesKdTree(std::size_t num_query) const;
  // Whether the KD-trees are the map file's (read, not built).
  bool UsesStoredForest() const { return forest_ != nullptr && forest_ == &map_.forest; }
  // Sizes guided matching's buffers for up to `max_query` keypoints in images of `camera`, so
  // that the first frames on a new map allocate (and free) nothing.
  void Reserve(std::size_t max_query, const Camera& camera);

  // Prior-guided matching for video: projects the map's keypoints with a predicted pose and
  // compares each only with the query keypoints near its projection; the ratio test is taken
  // among those candidates, and a query claimed by several keypoints keeps the nearest. Query
  // keypoints are in the pixels of `camera`.
  void MatchGuided(const Features& query, const Camera& camera,
                   const Rigid3& predicted_cam_from_world, std::vector<Match2D3D>* matches);
  // The same with another window and ratio (re-matching with a found pose).
  void MatchGuided(const Features& query, const Camera& camera,
                   const Rigid3& predicted_cam_from_world, double window_px, double ratio,
                   std::vector<Match2D3D>* matches);
  // How many map keypoints the last guided matching projected.
  std::size_t guided_keypoints_projected() const { return guided_projected_; }

 private:
  void MatchExact(const Features& query, std::vector<Match2D3D>* matches) const;
  void MatchKdTree(const Features& query, std::vector<Match2D3D>* matches) const;
  void KeepMutual(std::vector<Match2D3D>* matches) const;

  const KeypointMap& map_;
  MatcherOptions options_;
  std::vector<std::uint32_t> keypoint_of_row_;
  DescriptorForest built_forest_;  // when the map brings none that fits the options
  const DescriptorForest* forest_ = nullptr;
  std::unique_ptr<ForestSearch> search_;
  int neighbours_ = 2;  // 3 when several descriptors belong to one keypoint
  // Guided matching's grid of query keypoints and per-query best claims, reused from frame to
  // frame.
  KeypointGrid query_grid_;
  std::vector<float> claim_distance_;
  std::vector<std::uint32_t> claim_keypoint_;
  std::unique_ptr<LocalMap> local_map_;
  std::vector<std::uint32_t> local_keypoints_;
  // Per descriptor row: its training keypoint's size times its depth in that view over the
  // view's focal length (the size in world units); 0 where unknown (rows that are not one
  // view's, as a mean). The predicted size in a query is this times its focal length over its
  // depth.
  std::vector<float> row_world_size_;
  // Per descriptor row: the unit direction from its keypoint to its training view's centre; zero
  // where unknown (such rows are always compared).
  std::vector<Eigen::Vector3f> row_direction_;
  std::size_t guided_projected_ = 0;
  CameraDomainCache domain_;
};

}  // namespace sextant
