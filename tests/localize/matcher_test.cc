#include "sextant/localize/matcher.h"

#include <gtest/gtest.h>

#include <random>

#include "sextant/core/error.h"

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
                         ::testing::Values(MatcherIndex::kExact, MatcherIndex::kKdTree));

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
  std::uniform_int_distribution<int> byte(0, 255);
  std::vector<std::vector<std::vector<std::uint8_t>>> rows;
  for (int i = 0; i < 2000; ++i) {
    std::vector<std::uint8_t> r(kDescriptorSize);
    for (auto& v : r) v = static_cast<std::uint8_t>(byte(rng));
    rows.push_back({r});
  }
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

TEST(MatcherTest, OptionsAreChecked) {
  MatcherOptions o;
  o.ratio = 0;
  EXPECT_THROW(o.Check(), InputError);
}

}  // namespace
}  // namespace sextant
