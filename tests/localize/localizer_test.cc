// End to end on the quarter-resolution fountain with the standard split: a map built with the
// builder's defaults from the training model, the held-out queries localized against it.
#include "sextant/localize/localizer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "sextant/core/error.h"
#include "sextant/evaluation/pose_error.h"
#include "sextant/evaluation/pose_list.h"
#include "sextant/image/gray_decoder.h"
#include "sextant/map_builder/builder.h"
#include "sextant/sfm/colmap.h"
#include "sextant/sfm/normals.h"
#include "sextant/testing/data.h"

namespace sextant {
namespace {

// Built once per test binary: the tests share it.
std::shared_ptr<const KeypointMap> BuildQuarterMap(const std::filesystem::path& scene) {
  static std::shared_ptr<const KeypointMap> cached;
  if (cached) return cached;
  Reconstruction rec = ReadColmap(scene / "colmap" / "train_split" / "sparse_bin");
  EstimateNormals({}, &rec);
  MapBuilderOptions options;
  options.show_progress = false;
  cached =
      std::make_shared<const KeypointMap>(BuildKeypointMap(rec, scene / "images", options, {}).map);
  return cached;
}

// The quarter fountain (scene) and its map.
class LocalizerOnQuarter : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::filesystem::path data = testing::DataDir();
    ASSERT_FALSE(data.empty());
    scene = data / "strecha_fountain_P11_quarter";
    map = BuildQuarterMap(scene);
  }
  std::filesystem::path scene;
  std::shared_ptr<const KeypointMap> map;
};

TEST_F(LocalizerOnQuarter, HeldOutQueriesOfTheQuarterFountainWithinTheIssueThresholds) {
  Localizer localizer(map, {});
  const std::vector<PosedCamera> cameras = ReadPosedCameras(scene / "cameras_w2c.txt");
  std::vector<double> rotation, translation;
  for (std::size_t i = 2; i < cameras.size(); i += 4) {  // the split: every 4th from the 3rd
    const PosedCamera& query = cameras[i];
    const LocalizationResult r =
        localizer.Localize(ReadGrayImage(scene / "images" / query.name), query.camera);
    ASSERT_EQ(r.pose.verdict, PoseVerdict::kOk) << query.name << ": " << r.failure;
    const PoseError e = ComparePoses(r.pose.cam_from_world, query.cam_from_world);
    rotation.push_back(e.rotation_deg);
    translation.push_back(100 * e.translation_relative);
  }
  ASSERT_EQ(rotation.size(), 3u);
  std::sort(rotation.begin(), rotation.end());
  std::sort(translation.begin(), translation.end());
  EXPECT_LE(rotation[1], 0.05) << "median rotation error, degrees";
  EXPECT_LE(translation[1], 0.1) << "median eq. (3) error, percent";
}

TEST_F(LocalizerOnQuarter, GuidedMatchingFindsTheInliersGlobalMatchingFinds) {
  const PosedCamera query = ReadPosedCameras(scene / "cameras_w2c.txt")[6];
  Features features;
  CreateFeatureExtractor({})->Extract(ReadGrayImage(scene / "images" / query.name), &features);

  // Global matches that the true pose confirms (within 2 px): the correct ones.
  DescriptorMatcher matcher(*map, {});
  std::vector<Match2D3D> global, guided;
  matcher.Match(features, &global);
  std::set<std::pair<std::uint32_t, std::uint32_t>> correct;
  for (const Match2D3D& m : global) {
    const Eigen::Vector2d uv =
        query.camera.ImageFromCam(query.cam_from_world * map->positions[m.keypoint]);
    const Keypoint& k = features.keypoints[m.query];
    if ((uv - Eigen::Vector2d(k.x, k.y)).norm() < 2) correct.insert({m.query, m.keypoint});
  }
  ASSERT_GT(correct.size(), 100u);
  // Guided by a pose a little off the truth (as a prediction from the last frame would be).
  Rigid3 predicted = query.cam_from_world;
  predicted.rotation =
      (Eigen::Quaterniond(Eigen::AngleAxisd(0.005, Eigen::Vector3d::UnitY())) * predicted.rotation)
          .normalized();
  matcher.MatchGuided(features, query.camera, predicted, &guided);
  std::size_t found = 0;
  for (const Match2D3D& m : guided) found += correct.count({m.query, m.keypoint});
  EXPECT_GE(found, 0.9 * static_cast<double>(correct.size()))
      << found << " of " << correct.size() << " correct global matches found by guided matching";

  Localizer localizer(map, {});
  const LocalizationResult r = localizer.LocalizeFeatures(features, query.camera, &predicted);
  EXPECT_EQ(r.mode, MatchingMode::kGuided);
  EXPECT_EQ(r.pose.verdict, PoseVerdict::kOk);
  EXPECT_LT(ComparePoses(r.pose.cam_from_world, query.cam_from_world).rotation_deg, 0.05);
}

TEST_F(LocalizerOnQuarter, AWrongPredictionFallsBackToGlobalMatching) {
  const PosedCamera query = ReadPosedCameras(scene / "cameras_w2c.txt")[2];
  Localizer localizer(map, {});
  // A prediction looking the other way: nothing projects near the right keypoints.
  Rigid3 wrong = query.cam_from_world;
  wrong.rotation =
      (Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY())) * wrong.rotation)
          .normalized();
  const LocalizationResult r =
      localizer.Localize(ReadGrayImage(scene / "images" / query.name), query.camera, &wrong);
  EXPECT_EQ(r.mode, MatchingMode::kGlobal);
  EXPECT_EQ(r.pose.verdict, PoseVerdict::kOk);
  EXPECT_LT(ComparePoses(r.pose.cam_from_world, query.cam_from_world).rotation_deg, 0.1);
}

// `sextant map build`'s default: sextant-sift on the doubled image. Offline queries double theirs
// too; the tracker extracts at full resolution against the same map.
TEST_F(LocalizerOnQuarter, AMapOnTheDoubledImageServesQueriesAtEitherOctave) {
  Reconstruction rec = ReadColmap(scene / "colmap" / "train_split" / "sparse_bin");
  EstimateNormals({}, &rec);
  MapBuilderOptions options;
  options.show_progress = false;
  ExtractorOptions doubled;
  doubled.implementation = kSextantSiftName;
  doubled.contrast_threshold = 0.02;
  doubled.sextant_sift.first_octave = -1;
  auto doubled_map = std::make_shared<const KeypointMap>(
      BuildKeypointMap(rec, scene / "images", options, doubled).map);
  const KeypointMap& map_view = *doubled_map;
  const PosedCamera query = ReadPosedCameras(scene / "cameras_w2c.txt")[6];
  const cv::Mat image = ReadGrayImage(scene / "images" / query.name);
  LocalizerOptions offline;
  offline.extractor = ExtractorOptionsFromInfo(map_view.extractor);
  LocalizerOptions tracker;
  tracker.extractor = TrackerExtractorOptions(map_view.extractor);
  ASSERT_EQ(tracker.extractor.sextant_sift.first_octave, 0);
  Localizer at_map_octave(doubled_map, offline), at_full_resolution(doubled_map, tracker);
  const LocalizationResult a = at_map_octave.Localize(image, query.camera);
  const LocalizationResult b = at_full_resolution.Localize(image, query.camera);
  ASSERT_EQ(a.pose.verdict, PoseVerdict::kOk) << a.failure;
  ASSERT_EQ(b.pose.verdict, PoseVerdict::kOk) << b.failure;
  EXPECT_LT(ComparePoses(a.pose.cam_from_world, query.cam_from_world).rotation_deg, 0.05);
  EXPECT_LT(ComparePoses(b.pose.cam_from_world, query.cam_from_world).rotation_deg, 0.05);
  // The doubled image finds the map's fine keypoints that full resolution cannot.
  EXPECT_GT(a.keypoints, 2 * b.keypoints);
  EXPECT_GT(a.pose.num_inliers, b.pose.num_inliers);

  // Another contrast is another extractor, first octave or not.
  LocalizerOptions other = tracker;
  other.extractor.contrast_threshold = 0.04;
  EXPECT_THROW(Localizer(doubled_map, other), InputError);
}

TEST(LocalizerTest, AMapOfAnotherExtractorIsRefused) {
  auto map = std::make_shared<KeypointMap>();
  map->extractor = {"opencv-sift", "4.6.0", "layers=3;descriptor=rootsift"};
  try {
    Localizer localizer(map, {});
    FAIL() << "accepted a map of another extractor";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("rootsift"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace sextant
