// The defaults of every map built and BuildMapFile's checks of its input.
#include "sextant/map_builder/map_build.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

#include "sextant/core/error.h"
#include "sextant/testing/data.h"
#include "sextant/testing/errors.h"

namespace sextant {
namespace {

std::string ErrorOfBuild(const MapBuildJob& job) {
  return testing::InputErrorOf([&] { BuildMapFile(job); });
}

TEST(MapBuildDefaults, TheRealTimeExtractorWithItsOwnContrast) {
  const ExtractorOptions e = DefaultMapExtractorOptions();
  EXPECT_EQ(e.implementation, kDefaultMapExtractor);
  EXPECT_EQ(e.contrast_threshold, kDefaultMapSextantSiftContrast);
  EXPECT_EQ(e.sextant_sift.first_octave, kDefaultMapFirstOctave);
  EXPECT_NO_THROW(e.Check());
  // The extractor registry knows the default by that name.
  EXPECT_EQ(CreateFeatureExtractor(e)->Info().name, kDefaultMapExtractor);
  // A job starts from the same defaults.
  const MapBuildJob job;
  EXPECT_EQ(job.extractor.implementation, kDefaultMapExtractor);
  EXPECT_EQ(job.extractor.contrast_threshold, kDefaultMapSextantSiftContrast);
  EXPECT_EQ(job.normals, "pca");
  EXPECT_TRUE(job.first_octave_from_images);
  // Doubled up to 2000 px, full resolution above.
  EXPECT_EQ(kDefaultMapFirstOctave, -1);
  EXPECT_EQ(DefaultMapFirstOctave(640), -1);
  EXPECT_EQ(DefaultMapFirstOctave(kDefaultMapMaxDoubledSide), -1);
  EXPECT_EQ(DefaultMapFirstOctave(3072), 0);
  // Another extractor keeps its own default threshold.
  EXPECT_EQ(DefaultMapContrastThreshold("opencv-sift"), ExtractorOptions{}.contrast_threshold);
  EXPECT_EQ(DefaultMapContrastThreshold(kDefaultMapExtractor), kDefaultMapSextantSiftContrast);
}

TEST(BuildMapFileTest, BadInputNamesTheFileOrTheField) {
  testing::ScratchDir dir;
  MapBuildJob job;
  job.sfm = dir / "no_model";
  job.images = dir.path();
  job.out = dir / "map.smap";
  EXPECT_THAT(ErrorOfBuild(job), ::testing::HasSubstr("no_model"));
  job.sfm = dir / "bundle.out";  // read as Bundler: its list.txt beside it is looked for first
  EXPECT_THAT(ErrorOfBuild(job), ::testing::HasSubstr("list.txt: cannot open"));
  MapBuildJob normals = job;
  normals.normals = "sideways";
  EXPECT_THAT(ErrorOfBuild(normals), ::testing::HasSubstr("normals must be pca, view or none"));
  MapBuildJob radius = job;
  radius.builder.th_d = -1;
  EXPECT_THAT(ErrorOfBuild(radius), ::testing::HasSubstr("th_d"));
  MapBuildJob extractor = job;
  extractor.extractor.implementation = "surf";
  EXPECT_THAT(ErrorOfBuild(extractor), ::testing::HasSubstr("surf"));
  EXPECT_FALSE(std::filesystem::exists(job.out));
}

}  // namespace
}  // namespace sextant
