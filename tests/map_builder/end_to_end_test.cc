// End to end on the quarter-resolution fountain: build a map from the training split, check its
// invariants, round-trip the file and see a damaged copy refused.
#include <gtest/gtest.h>

#include <fstream>
#include <set>

#include "sextant/core/error.h"
#include "sextant/map/map_file.h"
#include "sextant/map_builder/builder.h"
#include "sextant/map_builder/map_build.h"
#include "sextant/sfm/colmap.h"
#include "sextant/sfm/normals.h"
#include "sextant/testing/data.h"

namespace sextant {
namespace {

class FountainQuarter : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const std::filesystem::path data = testing::FindDataDir();
    if (data.empty()) return;
    scene_ = data / "strecha_fountain_P11_quarter";
    rec_ = new Reconstruction(ReadColmap(scene_ / "colmap" / "train_split" / "sparse_bin"));
    EstimateNormals({}, rec_);
    MapBuilderOptions options;
    options.show_progress = false;
    result_ = new MapBuildResult(BuildKeypointMap(*rec_, scene_ / "images", options, {}));
  }
  static void TearDownTestSuite() {
    delete result_;
    delete rec_;
  }
  void SetUp() override {
    ASSERT_FALSE(testing::DataDir().empty());
    ASSERT_NE(result_, nullptr);
  }

  static inline std::filesystem::path scene_;
  static inline Reconstruction* rec_ = nullptr;
  static inline MapBuildResult* result_ = nullptr;
};

TEST_F(FountainQuarter, MapHoldsItsInvariants) {
  const KeypointMap& map = result_->map;
  const MapBuilderOptions defaults;
  EXPECT_EQ(map.Validate(), "");
  EXPECT_EQ(map.points_in, rec_->points.size());
  EXPECT_EQ(map.images.size(), 8u);  // 11 images, 3 held out by the split
  // A useful map: hundreds of keypoints, a minority of the points in.
  EXPECT_GT(map.size(), 300u);
  EXPECT_LT(map.size(), map.points_in / 2);
  // Every view's descriptor (the default aggregation): one per observation.
  EXPECT_EQ(map.num_descriptors(), map.observations.size());
  for (std::size_t i = 0; i < map.size(); ++i) {
    ASSERT_GT(map.num_detected[i], defaults.th_v) << i;
    ASSERT_GE(map.num_detected[i], defaults.min_detection_ratio * map.num_visible[i]) << i;
    ASSERT_LE(map.num_detected[i], map.num_visible[i]) << i;
    ASSERT_EQ(map.observation_offsets[i + 1] - map.observation_offsets[i], map.num_detected[i]);
    // Each observation lies within th_d of the point's projection into its image.
    std::set<std::uint32_t> images;
    for (std::uint32_t o = map.observation_offsets[i]; o < map.observation_offsets[i + 1]; ++o) {
      const KeypointObservation& obs = map.observations[o];
      const TrainingImage& im = map.images[obs.image_index];
      const Eigen::Vector2d projected =
          im.camera.ImageFromCam(im.cam_from_world * map.positions[i]);
      ASSERT_LT((projected - Eigen::Vector2d(obs.x, obs.y)).norm(), result_->statistics.th_d);
      images.insert(obs.image_index);
    }
    ASSERT_EQ(images.size(), map.num_detected[i]) << "one observation per image";
  }
  EXPECT_EQ(map.extractor.name, "opencv-sift");
}

TEST_F(FountainQuarter, FileRoundTripsAndADamagedCopyIsRefused) {
  testing::ScratchDir dir;
  WriteMap(result_->map, dir / "fountain.smap");
  const KeypointMap loaded = ReadMap(dir / "fountain.smap");
  EXPECT_EQ(loaded.positions, result_->map.positions);
  EXPECT_EQ(loaded.descriptors, result_->map.descriptors);
  EXPECT_EQ(loaded.num_detected, result_->map.num_detected);
  EXPECT_EQ(loaded.extractor, result_->map.extractor);

  std::string bytes = testing::ReadFile(dir / "fountain.smap");
  bytes[bytes.size() / 2] = static_cast<char>(bytes[bytes.size() / 2] ^ 1);
  {
    std::ofstream out(dir / "flipped.smap", std::ios::binary);
    out << bytes;
  }
  try {
    ReadMap(dir / "flipped.smap");
    FAIL() << "a flipped byte was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("checksum"), std::string::npos) << e.what();
  }
}

TEST_F(FountainQuarter, ThePaperRuleKeepsAlmostNothingOnEightImages) {
  // th_v = 7 asks for a keypoint in all 8 training images and the literal count rejects
  // SIFT's orientation duplicates (shared/notes/paper-method-prototype.md measured 2).
  MapBuilderOptions paper = MapBuilderOptions::Paper();
  paper.show_progress = false;
  const MapBuildResult r = BuildKeypointMap(*rec_, scene_ / "images", paper, {});
  EXPECT_LT(r.map.size(), 20u);
  EXPECT_LT(r.map.size(), result_->map.size() / 20);
}

TEST_F(FountainQuarter, MissingImageIsReportedBeforeWork) {
  testing::ScratchDir empty;
  try {
    BuildKeypointMap(*rec_, empty.path(), {}, {});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("missing"), std::string::npos) << e.what();
  }
}

// `sextant map build`'s path with every default: the map records the default extractor.
TEST_F(FountainQuarter, BuildMapFileWritesAMapWithTheDefaults) {
  testing::ScratchDir dir;
  MapBuildJob job;
  job.sfm = scene_ / "colmap" / "train_split" / "sparse_bin";
  job.images = scene_ / "images";
  job.out = dir / "fountain.smap";
  job.builder.show_progress = false;
  BuildMapFile(job);
  const KeypointMap map = ReadMap(job.out);
  EXPECT_EQ(map.Validate(), "");
  EXPECT_EQ(map.extractor.name, kDefaultMapExtractor);
  EXPECT_GT(map.size(), 100u);
  EXPECT_EQ(ExtractorOptionsFromInfo(map.extractor).contrast_threshold,
            kDefaultMapSextantSiftContrast);
}

}  // namespace
}  // namespace sextant
