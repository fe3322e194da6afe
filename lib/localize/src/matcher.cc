#include "sextant/localize/matcher.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include "descriptor_distance.h"
#include "forest_search.h"
#include "local_map.h"
#include "sextant/core/error.h"

namespace sextant {

void MatcherOptions::Check() const {
  auto fail = [](const std::string& what) { throw InputError("matcher option " + what); };
  if (!(ratio > 0 && ratio <= 1)) fail(fmt::format("ratio must be in (0, 1], got {}", ratio));
  if (kd_trees < 1 || kd_trees > 32) fail("kd_trees must be in [1, 32]");
  if (kd_checks < 1) fail("kd_checks must be >= 1");
  if (!(exact_max_pairs >= 0)) fail("exact_max_pairs must be >= 0");
  if (!(guided_window_px >= 1 && guided_window_px <= 1000)) {
    fail(fmt::format("guided_window_px must be in [1, 1000], got {}", guided_window_px));
  }
  if (!(guided_ratio > 0 && guided_ratio <= 1)) {
    fail(fmt::format("guided_ratio must be in (0, 1], got {}", guided_ratio));
  }
  if (!(rematch_window_px >= 1 && rematch_window_px <= 1000)) {
    fail(fmt::format("rematch_window_px must be in [1, 1000], got {}", rematch_window_px));
  }
  if (!(rematch_ratio > 0 && rematch_ratio <= 1)) {
    fail(fmt::format("rematch_ratio must be in (0, 1], got {}", rematch_ratio));
  }
  if (!(guided_scale_factor == 0 || (guided_scale_factor >= 1 && guided_scale_factor <= 100))) {
    fail(fmt::format("guided_scale_factor must be 0 (off) or in [1, 100], got {}",
                     guided_scale_factor));
  }
  if (guided_views_per_keypoint < 0 || guided_views_per_keypoint > kMaxGuidedViewsPerKeypoint) {
    fail(fmt::format("guided_views_per_keypoint must be 0 (every view) or in [1, {}], got {}",
                     kMaxGuidedViewsPerKeypoint, guided_views_per_keypoint));
  }
  if (guided_max_keypoints > (std::size_t{1} << 26)) {
    fail(fmt::format("guided_max_keypoints must be at most {}, got {}", std::size_t{1} << 26,
                     guided_max_keypoints));
  }
}

DescriptorMatcher::DescriptorMatcher(const KeypointMap& map, const MatcherOptions& options)
    : map_(map), options_(options) {
  options_.Check();
  keypoint_of_row_.resize(map.num_descriptors());
  for (std::size_t i = 0; i < map.size(); ++i) {
    for (std::uint32_t d = map.descriptor_offsets[i]; d < map.descriptor_offsets[i + 1]; ++d) {
      keypoint_of_row_[d] = static_cast<std::uint32_t>(i);
    }
  }
  if (map.num_descriptors() > map.size()) neighbours_ = 3;
  if (options_.index != MatcherIndex::kExact && map.num_descriptors() >= 2) {
    if (map.forest.trees() == static_cast<std::size_t>(options_.kd_trees)) {
      forest_ = &map.forest;
    } else {
      ForestOptions forest_options;
      forest_options.trees = options_.kd_trees;
      built_forest_ =
          BuildDescriptorForest(map.descriptors.data(), map.num_descriptors(), forest_options);
      forest_ = &built_forest_;
    }
    search_ =
        std::make_unique<ForestSearch>(*forest_, map.descriptors.data(), map.num_descriptors());
  }
  local_map_ = std::make_unique<LocalMap>(map, options_.guided_max_keypoints);
  if (local_map_->active()) local_keypoints_.reserve(options_.guided_max_keypoints);
  // Each row's size in the world, where the rows are the observations' own (every view's
  // descriptor, aggregation "all"): one row per observation, in the same order.
  row_world_size_.assign(map.num_descriptors(), 0.0f);
  row_direction_.assign(map.num_descriptors(), Eigen::Vector3f::Zero());
  if (map.observation_offsets.size() == map.size() + 1) {
    for (std::size_t i = 0; i < map.size(); ++i) {
      const std::uint32_t rows = map.descriptor_offsets[i + 1] - map.descriptor_offsets[i];
      const std::uint32_t views = map.observation_offsets[i + 1] - map.observation_offsets[i];
      if (rows != views) continue;
      for (std::uint32_t k = 0; k < rows; ++k) {
        const KeypointObservation& o = map.observations[map.observation_offsets[i] + k];
        if (o.image_index >= map.images.size() || !(o.scale > 0)) continue;
        const TrainingImage& view = map.images[o.image_index];
        const std::uint32_t row = map.descriptor_offsets[i] + k;
        // Distances rather than depths, so that fisheye views beyond 90 degrees count too.
        const double depth = (view.cam_from_world * map.positions[i]).norm();
        if (depth > 0 && view.camera.fx > 0 && options_.guided_scale_factor > 0) {
          row_world_size_[row] = static_cast<float>(o.scale * depth / view.camera.fx);
        }
        const Eigen::Vector3d to_view = view.cam_from_world.Centre() - map.positions[i];
        if (options_.guided_views_per_keypoint > 0 && to_view.norm() > 0) {
          row_direction_[row] = to_view.normalized().cast<float>();
        }
      }
    }
  }
}

DescriptorMatcher::~DescriptorMatcher() = default;

bool DescriptorMatcher::UsesKdTree(std::size_t num_query) const {
  if (!search_) return false;
  if (options_.index == MatcherIndex::kKdTree) return true;
  return static_cast<double>(map_.num_descriptors()) * static_cast<double>(num_query) >
         options_.exact_max_pairs;
}

void DescriptorMatcher::Match(const Features& query, std::vector<Match2D3D>* matches) const {
  matches->clear();
  if (query.size() == 0 || map_.num_descriptors() < 2) return;
  if (UsesKdTree(query.size())) {
    MatchKdTree(query, matches);
  } else {
    MatchExact(query, matches);
  }
  if (options_.mutual) KeepMutual(matches);
}

namespace {

// Nearest and second nearest map keypoint (a second descriptor of the same keypoint does not
// compete), from candidate rows sorted by distance.
struct Nearest {
  std::uint32_t keypoint = 0;
  float best = std::numeric_limits<float>::infinity();
  float second = std::numeric_limits<float>::infinity();
};

}  // namespace

void DescriptorMatcher::MatchExact(const Features& query, std::vector<Match2D3D>* matches) const {
  const std::size_t rows = map_.num_descriptors();
  const float ratio2 = static_cast<float>(options_.ratio * options_.ratio);
  for (std::size_t q = 0; q < query.size(); ++q) {
    const std::uint8_t* a = query.descriptors.data() + q * kDescriptorSize;
    std::int32_t best = std::numeric_limits<std::int32_t>::max(), second = best;
    std::uint32_t best_keypoint = 0;
    for (std::size_t r = 0; r < rows; ++r) {
      const std::int32_t d2 = SquaredDistance(a, map_.descriptors.data() + r * kDescriptorSize);
      const std::uint32_t keypoint = keypoint_of_row_[r];
      if (d2 < best) {
        if (keypoint != best_keypoint || best == std::numeric_limits<std::int32_t>::max()) {
          second = best;
        }
        best = d2;
        best_keypoint = keypoint;
      } else if (d2 < second && keypoint != best_keypoint) {
        second = d2;
      }
    }
    if (static_cast<float>(best) < ratio2 * static_cast<float>(second)) {
      matches->push_back(
          {static_cast<std::uint32_t>(q), best_keypoint, std::sqrt(static_cast<float>(best))});
    }
  }
}

void DescriptorMatcher::MatchKdTree(const Features& query, std::vector<Match2D3D>* matches) const {
  const std::int64_t ratio2_scaled = std::llround(options_.ratio * options_.ratio * 65536);
  std::uint32_t rows[ForestSearch::kMaxNeighbours];
  std::int32_t distances[ForestSearch::kMaxNeighbours];  // squared L2
  for (std::size_t q = 0; q < query.size(); ++q) {
    const int found = search_->Search(query.descriptors.data() + q * kDescriptorSize, neighbours_,
                                      options_.kd_checks, rows, distances);
    if (found == 0) continue;
    const std::uint32_t keypoint = keypoint_of_row_[rows[0]];
    std::int64_t second = -1;  // none: the match stands alone
    for (int k = 1; k < found; ++k) {
      if (keypoint_of_row_[rows[k]] != keypoint) {
        second = distances[k];
        break;
      }
    }
    // best < ratio^2 * second, in integers.
    if (second < 0 || std::int64_t{distances[0]} * 65536 < ratio2_scaled * second) {
      matches->push_back(
          {static_cast<std::uint32_t>(q), keypoint, std::sqrt(static_cast<float>(distances[0]))});
    }
  }
}

void DescriptorMatcher::Reserve(std::size_t max_query, const Camera& camera) {
  // The smaller window has the finer grid.
  const double window = std::min(options_.guided_window_px, options_.rematch_window_px);
  query_grid_.Reserve(max_query, camera.width, camera.height, window);
  claim_distance_.reserve(max_query);
  claim_keypoint_.reserve(max_query);
}

void DescriptorMatcher::MatchGuided(const Features& query, const Camera& camera,
                                    const Rigid3& predicted, std::vector<Match2D3D>* matches) {
  MatchGuided(query, camera, predicted, options_.guided_window_px, options_.guided_ratio, matches);
}

void DescriptorMatcher::MatchGuided(const Features& query, const Camera& camera,
                                    const Rigid3& predicted, double window_px, double ratio,
                                    std::vector<Match2D3D>* matches) {
  matches->clear();
  const double window = window_px;
  query_grid_.Build(query.keypoints, camera.width, camera.height, window);
  claim_distance_.assign(query.size(), std::numeric_limits<float>::infinity());
  claim_keypoint_.assign(query.size(), 0);

  const float ratio2 = static_cast<float>(ratio * ratio);
  const CameraDomain& domain = domain_.Of(camera);
  // The query's smallest keypoint: a map row predicted smaller than this over the factor cannot
  // be among them.
  const float factor = static_cast<float>(options_.guided_scale_factor);
  float smallest = std::numeric_limits<float>::infinity();
  if (factor > 0) {
    for (const Keypoint& k : query.keypoints) smallest = std::min(smallest, k.scale);
  }
  const float focal = static_cast<float>(camera.fx);
  const Eigen::Vector3d centre = predicted.Centre();
  const int views = options_.guided_views_per_keypoint;
  std::uint32_t picked[MatcherOptions::kMaxGuidedViewsPerKeypoint];
  float picked_cosine[MatcherOptions::kMaxGuidedViewsPerKeypoint];
  auto consider = [&](std::uint32_t i) {
    const Eigen::Vector3d in_camera = predicted * map_.positions[i];
    Eigen::Vector2d uv;
    if (!camera.Project(in_camera, domain, &uv)) return;
    if (uv.x() < -window || uv.y() < -window || uv.x() > camera.width + window ||
        uv.y() > camera.height + window) {
      return;
    }
    // Predicted size = world size x size_per_world; rows of unknown size (0) always compare.
    const float size_per_world = focal / static_cast<float>(std::max(in_camera.norm(), 1e-9));
    const std::uint32_t first = map_.descriptor_offsets[i], last = map_.descriptor_offsets[i + 1];
    // The rows to compare: every row, or those of the views nearest the predicted viewpoint
    // (rows of unknown direction count as nearest).
    const bool every_row = views == 0 || last - first <= static_cast<std::uint32_t>(views);
    std::uint32_t rows = every_row ? last - first : 0;
    auto row_at = [&](std::uint32_t r) { return every_row ? first + r : picked[r]; };
    if (!every_row) {
      const Eigen::Vector3f towards = (centre - map_.positions[i]).normalized().cast<float>();
      for (std::uint32_t d = first; d < last; ++d) {
        const Eigen::Vector3f& direction = row_direction_[d];
        const float cosine = direction.isZero() ? 2.0f : direction.dot(towards);
        if (rows == static_cast<std::uint32_t>(views) && cosine <= picked_cosine[rows - 1])
          continue;
        std::uint32_t at = rows < static_cast<std::uint32_t>(views) ? rows++ : rows - 1;
        for (; at > 0 && picked_cosine[at - 1] < cosine; --at) {
          picked_cosine[at] = picked_cosine[at - 1];
          picked[at] = picked[at - 1];
        }
        picked_cosine[at] = cosine;
        picked[at] = d;
      }
    }
    if (factor > 0) {
      bool any = false;
      for (std::uint32_t r = 0; r < rows && !any; ++r) {
        const float world_size = row_world_size_[row_at(r)];
        any = !(world_size > 0) || world_size * size_per_world * factor >= smallest;
      }
      if (!any) return;
    }
    std::int32_t best = std::numeric_limits<std::int32_t>::max(), second = best;
    std::uint32_t best_query = 0;
    query_grid_.ForEachWithin(uv.x(), uv.y(), window, [&](std::uint32_t q, double) {
      const std::uint8_t* a = query.descriptors.data() + q * kDescriptorSize;
      const float size = query.keypoints[q].scale;
      for (std::uint32_t r = 0; r < rows; ++r) {
        const std::uint32_t d = row_at(r);
        if (factor > 0 && row_world_size_[d] > 0) {
          const float predicted_size = row_world_size_[d] * size_per_world;
          if (size > factor * predicted_size || predicted_size > factor * size) continue;
        }
        const std::int32_t d2 = SquaredDistance(a, map_.descriptors.data() + d * kDescriptorSize);
        if (d2 < best) {
          if (q != best_query) second = best;
          best = d2;
          best_query = q;
        } else if (d2 < second && q != best_query) {
          second = d2;
        }
      }
    });
    if (best == std::numeric_limits<std::int32_t>::max()) return;
    if (!(static_cast<float>(best) < ratio2 * static_cast<float>(second))) return;
    const float distance = std::sqrt(static_cast<float>(best));
    if (distance < claim_distance_[best_query]) {
      claim_distance_[best_query] = distance;
      claim_keypoint_[best_query] = i;
    }
  };
  if (local_map_->active()) {
    local_map_->Select(predicted, &local_keypoints_);
    for (const std::uint32_t i : local_keypoints_) consider(i);
    guided_projected_ = local_keypoints_.size();
  } else {
    for (std::size_t i = 0; i < map_.size(); ++i) consider(static_cast<std::uint32_t>(i));
    guided_projected_ = map_.size();
  }
  for (std::size_t q = 0; q < query.size(); ++q) {
    if (std::isfinite(claim_distance_[q])) {
      matches->push_back({static_cast<std::uint32_t>(q), claim_keypoint_[q], claim_distance_[q]});
    }
  }
}

void DescriptorMatcher::KeepMutual(std::vector<Match2D3D>* matches) const {
  // Per map keypoint, the nearest query wins; the others matched it by a weaker claim.
  std::vector<float> best(map_.size(), std::numeric_limits<float>::infinity());
  for (const Match2D3D& m : *matches) best[m.keypoint] = std::min(best[m.keypoint], m.distance);
  std::erase_if(*matches, [&](const Match2D3D& m) { return m.distance > best[m.keypoint]; });
}

}  // namespace sextant
