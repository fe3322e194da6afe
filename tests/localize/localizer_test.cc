// End to end on the quarter-resolution fountain with the standard split: a map built with the
// builder's defaults from the training model, the held-out queries localized against it.
#include "sextant/localize/localizer.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "sextant/core/error.h"
#include "sextant/localize/evaluation.h"
#include "sextant/map/builder.h"
#include "sextant/sfm/colmap.h"
#include "sextant/sfm/normals.h"
#include "sextant/sfm/posed_cameras.h"
#include "sextant/testing/data.h"

namespace sextant {
namespace {

std::shared_ptr<const KeypointMap> BuildQuarterMap(const std::filesystem::path& scene) {
  Reconstruction rec = ReadColmap(scene / "colmap" / "train_split" / "sparse_bin");
  EstimateNormals({}, &rec);
  MapBuilderOptions options;
  options.show_progress = false;
  return std::make_shared<const KeypointMap>(
      BuildKeypointMap(rec, scene / "images", options, {}).map);
}

TEST(LocalizerTest, HeldOutQueriesOfTheQuarterFountainWithinTheIssueThresholds) {
  const std::filesystem::path data = testing::DataDir();
  ASSERT_FALSE(data.empty());
  const std::filesystem::path scene = data / "strecha_fountain_P11_quarter";
  const auto map = BuildQuarterMap(scene);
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
