#include "sextant/localize/matcher.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "sextant/core/error.h"
#include "sextant/testing/alloc_counter.h"

namespace sextant {
namespace {

// A map whose keypoint i has descriptor rows given by `rows[i]`.
KeypointMap MapWith(const std::vector<std::vector<std::vector<std::uint8_t>>>& rows) {
  KeypointMap map;
  map.images.push_back({"a", {CameraModel::kPinhole, 10, 10, 5, 5, 5, 5}, {}});
  map.descriptor_offsets = {0};
  map.observation_offsets = {0};
  for (const auto& keypoint : rows) {
    map.positions.emplace_back(0, 0, 1);
    map.normals.emplace_back(0, 0, -1);
    map.num_visible.push_back(2);
    map.num_detected.push_back(2);
    for (const auto& r : keypoint)
      map.descriptors.insert(map.descriptors.end(), r.begin(), r.end());
    map.descriptor_offsets.push_back(static_cast<std::uint32_t>(map.num_descriptors()));
    map.observation_offsets.push_back(0);
  }
  return map;
}

std::vector<std::uint8_t> Row(std::uint8_t v, int first = 0, std::uint8_t first_value = 0) {
  std::vector<std::uint8_t> r(kDescriptorSize, v);
  for (int i = 0; i < first; ++i) r[static_cast<std::size_t>(i)] = first_value;
  return r;
}

Features Query(const std::vector<std::vector<std::uint8_t>>& rows) {
  Features f;
  for (const auto& r : rows) {
    f.keypoints.push_back({1, 1, 2, 0, 1});
    f.descriptors.insert(f.descriptors.end(), r.begin(), r.end());
  }
  return f;
}

// `count` keypoints of one random descriptor each, as MapWith takes them.
std::vector<std::vector<std::vector<std::uint8_t>>> RandomKeypoints(int count, std::mt19937& rng) {
  std::uniform_int_distribution<int> byte(0, 255);
  std::vector<std::vector<std::vector<std::uint8_t>>> rows;
  for (int i = 0; i < count; ++i) {
    std::vector<std::uint8_t> r(kDescriptorSize);
    for (auto& v : r) v = static_cast<std::uint8_t>(byte(rng));
    rows.push_back({r});
  }
  return rows;
}

class BothIndexes : public ::testing::TestWithParam<MatcherIndex> {};

TEST_P(BothIndexes, RatioTestKeepsDistinctiveMatchesOnly) {
  // Keypoint 0 = 10s, keypoint 1 = 100s, keypoint 2 = 104s (close to keypoint 1).
  const KeypointMap map = MapWith({{Row(10)}, {Row(100)}, {Row(104)}});
  MatcherOptions o;
  o.index = GetParam();
  const DescriptorMatcher matcher(map, o);
  std::vector<Match2D3D> matches;
  matcher.Match(Query({Row(11), Row(102)}), &matches);
  // The query near 10 is distinctive; the one between 100 and 104 is not.
  ASSERT_EQ(matches.size(), 1u);
  EXPECT_EQ(matches[0].query, 0u);
  EXPECT_EQ(matches[0].keypoint, 0u);
  EXPECT_NEAR(matches[0].distance, std::sqrt(128.0), 1e-3);
}

TEST_P(BothIndexes, ASecondDescriptorOfTheSamePointDoesNotCompete) {
  // Keypoint 0 keeps two descriptors (aggregation "all"), both near the query.
  const KeypointMap map = MapWith({{Row(100), Row(102)}, {Row(10)}});
  MatcherOptions o;
  o.index = GetParam();
  const DescriptorMatcher matcher(map, o);
  std::vector<Match2D3D> matches;
  matcher.Match(Query({Row(101)}), &matches);
  ASSERT_EQ(matches.size(), 1u);
  EXPECT_EQ(matches[0].keypoint, 0u);
}

INSTANTIATE_TEST_SUITE_P(Indexes, BothIndexes,
                         ::testing::Values(MatcherIndex::kExact, MatcherIndex::kKdTree),
                         [](const ::testing::TestParamInfo<MatcherIndex>& test_param) {
                           return test_param.param == MatcherIndex::kExact ? "Exact" : "KdTree";
                         });

TEST(MatcherTest, MutualCheckKeepsTheNearestQueryPerKeypoint) {
  const KeypointMap map = MapWith({{Row(10)}, {Row(200)}});
  MatcherOptions o;
  o.index = MatcherIndex::kExact;
  o.mutual = true;
  const DescriptorMatcher matcher(map, o);
  std::vector<Match2D3D> matches;
  matcher.Match(Query({Row(14), Row(11)}), &matches);
  ASSERT_EQ(matches.size(), 1u);
  EXPECT_EQ(matches[0].query, 1u);
}

TEST(MatcherTest, KdTreeAgreesWithExactOnRandomData) {
  std::mt19937 rng(3);
  const auto rows = RandomKeypoints(2000, rng);
  const KeypointMap map = MapWith(rows);
  // Queries: noisy copies of map descriptors.
  std::vector<std::vector<std::uint8_t>> q;
  std::normal_distribution<double> noise(0, 8);
  for (int i = 0; i < 300; ++i) {
    std::vector<std::uint8_t> r = rows[static_cast<std::size_t>(i * 5)][0];
    for (auto& v : r) v = static_cast<std::uint8_t>(std::clamp(v + noise(rng), 0.0, 255.0));
    q.push_back(r);
  }
  MatcherOptions exact_options, kd_options;
  exact_options.index = MatcherIndex::kExact;
  kd_options.index = MatcherIndex::kKdTree;
  std::vector<Match2D3D> exact, kd;
  DescriptorMatcher(map, exact_options).Match(Query(q), &exact);
  DescriptorMatcher(map, kd_options).Match(Query(q), &kd);
  ASSERT_GT(exact.size(), 280u);
  int same = 0;
  for (const Match2D3D& m : kd) {
    same += m.keypoint == m.query * 5;
  }
  EXPECT_GT(same, 0.9 * static_cast<double>(exact.size()));
}

// Two rooms 100 m apart, each seen by one training view: keypoints on a wall 5 m in front of the
// view, random descriptors. Keypoint 2 * per_room is seen by no view.
KeypointMap TwoRooms(int per_room) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> along(-2, 2);
  std::uniform_int_distribution<int> byte(0, 255);
  const Camera camera{CameraModel::kPinhole, 640, 480, 500, 500, 319.5, 239.5};
  KeypointMap map;
  map.descriptor_offsets = {0};
  map.observation_offsets = {0};
  for (int room = 0; room < 2; ++room) {
    const Eigen::Vector3d origin(100.0 * room, 0, 0);
    const Rigid3 view{Eigen::Quaterniond::Identity(), -origin};
    map.images.push_back({fmt::format("room{}", room), camera, view});
    for (int i = 0; i < per_room; ++i) {
      map.positions.push_back(origin + Eigen::Vector3d(along(rng), along(rng) * 0.7, 5));
      const Eigen::Vector2d uv = camera.ImageFromCam(view * map.positions.back());
      map.observations.push_back({static_cast<std::uint32_t>(room), static_cast<float>(uv.x()),
                                  static_cast<float>(uv.y()), 4, 0});
      map.observation_offsets.push_back(static_cast<std::uint32_t>(map.observations.size()));
    }
  }
  map.positions.emplace_back(0, 0, 6);  // in room 0's view, but observed by none
  map.observation_offsets.push_back(static_cast<std::uint32_t>(map.observations.size()));
  for (std::size_t i = 0; i < map.positions.size(); ++i) {
    map.normals.emplace_back(0, 0, -1);
    map.num_visible.push_back(1);
    map.num_detected.push_back(1);
    for (int d = 0; d < kDescriptorSize; ++d) {
      map.descriptors.push_back(static_cast<std::uint8_t>(byte(rng)));
    }
    map.descriptor_offsets.push_back(static_cast<std::uint32_t>(i + 1));
  }
  return map;
}

// The query a camera at `view` sees: every keypoint of the map that projects into it.
Features Seen(const KeypointMap& map, const Rigid3& view, const Camera& camera) {
  Features f;
  for (std::size_t i = 0; i < map.size(); ++i) {
    const Eigen::Vector3d p = view * map.positions[i];
    if (p.z() <= 0) continue;
    const Eigen::Vector2d uv = camera.ImageFromCam(p);
    if (uv.x() < 0 || uv.y() < 0 || uv.x() > 639 || uv.y() > 479) continue;
    f.keypoints.push_back({static_cast<float>(uv.x()), static_cast<float>(uv.y()), 4, 0, 1});
    const std::uint8_t* d = map.descriptors.data() + i * kDescriptorSize;
    f.descriptors.insert(f.descriptors.end(), d, d + kDescriptorSize);
  }
  return f;
}

TEST(MatcherTest, GuidedMatchingInALargeMapProjectsOnlyTheNearestViewsKeypoints) {
  constexpr int kPerRoom = 300;
  const KeypointMap map = TwoRooms(kPerRoom);
  const Camera camera = map.images[0].camera;
  MatcherOptions local_options, all_options;
  local_options.guided_max_keypoints = kPerRoom + 1;  // one room and the unobserved keypoint
  all_options.guided_max_keypoints = 0;
  DescriptorMatcher local(map, local_options), all(map, all_options);
  local.Reserve(1024, camera);
  for (int room = 0; room < 2; ++room) {
    SCOPED_TRACE(room);
    // A prediction a little off the room's training view.
    const Rigid3 truth = map.images[static_cast<std::size_t>(room)].cam_from_world;
    const Rigid3 predicted{truth.rotation, truth.translation + Eigen::Vector3d(0.02, 0, 0)};
    const Features query = Seen(map, truth, camera);
    ASSERT_EQ(query.size(), static_cast<std::size_t>(kPerRoom + (room == 0)));
    std::vector<Match2D3D> local_matches, all_matches;
    local_matches.reserve(1024);
    all.MatchGuided(query, camera, predicted, &all_matches);
    EXPECT_EQ(all.guided_keypoints_projected(), map.size());
    local.MatchGuided(query, camera, predicted, &local_matches);
    EXPECT_EQ(local.guided_keypoints_projected(), static_cast<std::size_t>(kPerRoom + 1));
    // The other room is out of view: narrowing loses no match.
    ASSERT_EQ(local_matches.size(), all_matches.size());
    ASSERT_GT(local_matches.size(), kPerRoom * 9u / 10);
    for (std::size_t i = 0; i < local_matches.size(); ++i) {
      EXPECT_EQ(local_matches[i].keypoint, all_matches[i].keypoint);
      const std::uint32_t k = local_matches[i].keypoint;
      const std::uint32_t room_of_k = k == 2 * kPerRoom ? 0 : k / kPerRoom;  // the unobserved one
      EXPECT_EQ(room_of_k, static_cast<std::uint32_t>(room)) << "keypoint " << k;
    }
    // Selecting and matching again on the reserved buffers allocates nothing.
    const testing::ThreadAllocations allocations;
    local.MatchGuided(query, camera, predicted, &local_matches);
    EXPECT_EQ(allocations.count(), 0u);
  }
}

TEST(MatcherTest, GuidedMatchingComparesOnlyKeypointsOfThePredictedSize) {
  const KeypointMap map = TwoRooms(200);  // observed at 4 px, 5 m away
  const Camera camera = map.images[0].camera;
  const Rigid3 view = map.images[0].cam_from_world;
  MatcherOptions by_size, every_size;
  every_size.guided_scale_factor = 0;
  DescriptorMatcher sized(map, by_size), unsized(map, every_size);
  sized.Reserve(1024, camera);
  std::vector<Match2D3D> matches;
  matches.reserve(1024);
  Features query = Seen(map, view, camera);
  sized.MatchGuided(query, camera, view, &matches);
  const std::size_t at_their_size = matches.size();
  EXPECT_GT(at_their_size, 180u);
  // The same keypoints at 3 px and 7 px: within a factor of 2 of the predicted 4 px.
  for (Keypoint& k : query.keypoints) k.scale = 3;
  sized.MatchGuided(query, camera, view, &matches);
  EXPECT_EQ(matches.size(), at_their_size);
  for (Keypoint& k : query.keypoints) k.scale = 7;
  sized.MatchGuided(query, camera, view, &matches);
  EXPECT_EQ(matches.size(), at_their_size);
  // Five times as large: no observed row is of that size, and none is compared,
  // allocation-free. The keypoint that no view observed (size unknown) is still compared.
  const std::uint32_t unobserved = 2 * 200;
  const auto only_unobserved = [&] {
    return std::all_of(matches.begin(), matches.end(),
                       [&](const Match2D3D& m) { return m.keypoint == unobserved; });
  };
  for (Keypoint& k : query.keypoints) k.scale = 20;
  const testing::ThreadAllocations allocations;
  sized.MatchGuided(query, camera, view, &matches);
  EXPECT_EQ(allocations.count(), 0u);
  EXPECT_LE(matches.size(), 1u);
  EXPECT_TRUE(only_unobserved());
  unsized.MatchGuided(query, camera, view, &matches);
  EXPECT_EQ(matches.size(), at_their_size);
  // Seen from twice as far, the 4 px training keypoints predict 2 px: 4 px is still in, 10 not.
  const Rigid3 farther{view.rotation, view.translation + Eigen::Vector3d(0, 0, 5)};
  Features far_query = Seen(map, farther, camera);
  ASSERT_GT(far_query.size(), 100u);
  sized.MatchGuided(far_query, camera, farther, &matches);
  EXPECT_GT(matches.size(), far_query.size() * 9 / 10);
  for (Keypoint& k : far_query.keypoints) k.scale = 10;
  sized.MatchGuided(far_query, camera, farther, &matches);
  EXPECT_LE(matches.size(), 1u);
  EXPECT_TRUE(only_unobserved());
}

// One keypoint 5 m ahead, with a descriptor row from each of four training views 0, 1, 2 and
// 3 m to its side (0, 11, 22 and 31 degrees off): the rows are 10, 12, 30 and 31 in every byte.
KeypointMap OneKeypointFourViews() {
  const Camera camera{CameraModel::kPinhole, 640, 480, 500, 500, 319.5, 239.5};
  KeypointMap map;
  map.positions.emplace_back(0, 0, 5);
  map.normals.emplace_back(0, 0, -1);
  map.num_visible.push_back(4);
  map.num_detected.push_back(4);
  map.descriptor_offsets = {0};
  map.observation_offsets = {0};
  const std::uint8_t values[] = {10, 12, 30, 31};
  for (std::uint32_t v = 0; v < 4; ++v) {
    const Rigid3 view{Eigen::Quaterniond::Identity(), Eigen::Vector3d(-1.0 * v, 0, 0)};
    map.images.push_back({fmt::format("view{}", v), camera, view});
    const Eigen::Vector2d uv = camera.ImageFromCam(view * map.positions[0]);
    map.observations.push_back({v, static_cast<float>(uv.x()), static_cast<float>(uv.y()), 4, 0});
    const std::vector<std::uint8_t> row = Row(values[v]);
    map.descriptors.insert(map.descriptors.end(), row.begin(), row.end());
  }
  map.descriptor_offsets.push_back(4);
  map.observation_offsets.push_back(4);
  return map;
}

TEST(MatcherTest, GuidedMatchingComparesTheRowsOfTheViewsNearestThePrediction) {
  const KeypointMap map = OneKeypointFourViews();
  const Camera camera = map.images[0].camera;
  const Rigid3 predicted = map.images[3].cam_from_world;  // where view 3 stood
  // The query keypoint at the keypoint's projection, with view 0's descriptor.
  Features query = Seen(map, predicted, camera);
  ASSERT_EQ(query.size(), 1u);
  const std::vector<std::uint8_t> like_view0 = Row(10);
  std::copy(like_view0.begin(), like_view0.end(), query.descriptors.begin());
  const float per_step = std::sqrt(static_cast<float>(kDescriptorSize));  // one step in every byte
  for (const auto& [views, distance] : std::vector<std::pair<int, float>>{
           {0, 0.0f}, {1, 21 * per_step}, {2, 20 * per_step}, {3, 2 * per_step}, {4, 0.0f}}) {
    SCOPED_TRACE(views);
    MatcherOptions options;
    options.guided_views_per_keypoint = views;
    DescriptorMatcher matcher(map, options);
    std::vector<Match2D3D> matches;
    matcher.MatchGuided(query, camera, predicted, &matches);
    ASSERT_EQ(matches.size(), 1u);
    EXPECT_FLOAT_EQ(matches[0].distance, distance);
  }
}

TEST(MatcherTest, TheMapsStoredForestIsSearchedWhenItFitsTheOptions) {
  std::mt19937 rng(4);
  const auto rows = RandomKeypoints(1000, rng);
  KeypointMap map = MapWith(rows);
  ForestOptions forest;
  forest.trees = 4;
  map.forest = BuildDescriptorForest(map.descriptors.data(), map.num_descriptors(), forest);
  MatcherOptions four, two;
  four.index = two.index = MatcherIndex::kKdTree;
  two.kd_trees = 2;
  const DescriptorMatcher stored(map, four), built(map, two);
  EXPECT_TRUE(stored.UsesStoredForest());
  EXPECT_FALSE(built.UsesStoredForest());  // another tree count: built on load
  // Both find a map row from a copy of it.
  std::vector<Match2D3D> matches;
  for (const DescriptorMatcher* m : {&stored, &built}) {
    m->Match(Query({rows[123][0], rows[456][0]}), &matches);
    ASSERT_EQ(matches.size(), 2u);
    EXPECT_EQ(matches[0].keypoint, 123u);
    EXPECT_EQ(matches[1].keypoint, 456u);
    EXPECT_EQ(matches[0].distance, 0.0f);
  }
}

TEST(MatcherTest, OptionsAreChecked) {
  MatcherOptions o;
  o.ratio = 0;
  EXPECT_THROW(o.Check(), InputError);
  o = {};
  o.guided_scale_factor = 0.5;
  EXPECT_THROW(o.Check(), InputError);
  o.guided_scale_factor = 0;
  EXPECT_NO_THROW(o.Check());
  o.guided_views_per_keypoint = -1;
  EXPECT_THROW(o.Check(), InputError);
  o.guided_views_per_keypoint = MatcherOptions::kMaxGuidedViewsPerKeypoint + 1;
  EXPECT_THROW(o.Check(), InputError);
  o.guided_views_per_keypoint = 0;
  EXPECT_NO_THROW(o.Check());
}

}  // namespace
}  // namespace sextant
