#include "sextant/features/extractor.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "sextant/core/error.h"
#include "sextant/image/gray_decoder.h"
#include "sextant/testing/data.h"
#include "sextant/testing/textured_image.h"

namespace sextant {
namespace {

using testing::TexturedImage;

TEST(ExtractorTest, FindsKeypointsWithByteDescriptors) {
  auto extractor = CreateFeatureExtractor({});
  Features f;
  extractor->Extract(TexturedImage(320, 240, 1), &f);
  ASSERT_GT(f.size(), 100u);
  EXPECT_EQ(f.descriptors.size(), f.size() * kDescriptorSize);
  for (const Keypoint& k : f.keypoints) {
    EXPECT_GE(k.x, -0.5f);
    EXPECT_LT(k.x, 319.5f);
    EXPECT_GT(k.scale, 0.f);
  }
  // OpenCV's SIFT bytes have an L2 norm near 512.
  double norm = 0;
  for (int d = 0; d < kDescriptorSize; ++d) norm += std::pow(f.Descriptor(0)[d], 2);
  EXPECT_NEAR(std::sqrt(norm), 512, 30);
}

TEST(ExtractorTest, SameImageGivesSameFeatures) {
  auto extractor = CreateFeatureExtractor({});
  Features a, b;
  const cv::Mat image = TexturedImage(200, 150, 2);
  extractor->Extract(image, &a);
  extractor->Extract(image, &b);
  EXPECT_EQ(a.descriptors, b.descriptors);
}

TEST(ExtractorTest, InfoRecordsTheSettingsThatChangeDescriptors) {
  ExtractorOptions sift, root;
  root.normalization = DescriptorNormalization::kRootSift;
  const ExtractorInfo a = CreateFeatureExtractor(sift)->Info();
  const ExtractorInfo b = CreateFeatureExtractor(root)->Info();
  EXPECT_EQ(a.name, "opencv-sift");
  EXPECT_NE(a, b);
  ExtractorOptions capped = sift;
  capped.max_features = 100;
  EXPECT_EQ(CreateFeatureExtractor(capped)->Info(), a);
}

TEST(ExtractorTest, OnlySextantSiftsFirstOctaveMayDifferBetweenAMapAndItsQueries) {
  ExtractorOptions doubled;
  doubled.implementation = kSextantSiftName;
  doubled.sextant_sift.first_octave = -1;
  ExtractorOptions full = doubled, halved = doubled, other_contrast = doubled, root = doubled;
  full.sextant_sift.first_octave = 0;
  halved.sextant_sift.first_octave = 1;
  other_contrast.contrast_threshold = 0.02;
  root.normalization = DescriptorNormalization::kRootSift;
  const auto info = [](const ExtractorOptions& o) { return CreateFeatureExtractor(o)->Info(); };
  const ExtractorInfo map = info(doubled);
  EXPECT_TRUE(DescriptorsComparable(map, map));
  EXPECT_TRUE(DescriptorsComparable(map, info(full)));
  EXPECT_TRUE(DescriptorsComparable(info(full), map));
  EXPECT_TRUE(DescriptorsComparable(map, info(halved)));
  EXPECT_FALSE(DescriptorsComparable(map, info(other_contrast)));
  EXPECT_FALSE(DescriptorsComparable(map, info(root)));
  EXPECT_FALSE(DescriptorsComparable(map, info(ExtractorOptions{})));  // opencv-sift
  ExtractorInfo other_version = map;
  other_version.version += "1";
  EXPECT_FALSE(DescriptorsComparable(map, other_version));
  // opencv-sift has no first octave to differ in: its identities must be equal.
  ExtractorOptions opencv;
  EXPECT_TRUE(DescriptorsComparable(info(opencv), info(opencv)));

  // The tracker never doubles the image; it keeps the map's other settings and a halving octave.
  const ExtractorOptions tracked = TrackerExtractorOptions(map);
  EXPECT_EQ(tracked.sextant_sift.first_octave, 0);
  EXPECT_EQ(tracked.contrast_threshold, doubled.contrast_threshold);
  EXPECT_EQ(TrackerExtractorOptions(info(halved)).sextant_sift.first_octave, 1);
  EXPECT_EQ(TrackerExtractorOptions(info(full)).sextant_sift.first_octave, 0);
}

TEST(ExtractorTest, RootSiftHasUnitNormAtByteScale) {
  std::uint8_t sift[kDescriptorSize] = {}, root[kDescriptorSize];
  for (int d = 0; d < kDescriptorSize; ++d) sift[d] = static_cast<std::uint8_t>((d * 37) % 120);
  RootSiftFromSift(sift, root);
  double norm = 0;
  for (int d = 0; d < kDescriptorSize; ++d) norm += root[d] * root[d];
  EXPECT_NEAR(std::sqrt(norm), 512, 3);
  // Monotone: larger SIFT bins stay larger.
  EXPECT_GT(root[3], root[1]);
}

TEST(ExtractorTest, BadOptionsNameTheField) {
  ExtractorOptions o;
  o.num_octave_layers = 0;
  try {
    o.Check();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("num_octave_layers"), std::string::npos);
  }
  o = {};
  o.implementation = "orb";
  EXPECT_THROW(CreateFeatureExtractor(o), InputError);
}

TEST(ReadGrayImageTest, MissingAndCorruptImagesAreInputErrors) {
  testing::ScratchDir dir;
  EXPECT_THROW(ReadGrayImage(dir / "missing.png"), InputError);
  std::ofstream(dir / "corrupt.jpg") << "not a jpeg";
  try {
    ReadGrayImage(dir / "corrupt.jpg");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("corrupt.jpg"), std::string::npos);
  }
  cv::imwrite((dir / "ok.png").string(), TexturedImage(40, 30, 3));
  EXPECT_EQ(ReadGrayImage(dir / "ok.png").cols, 40);
}

}  // namespace
}  // namespace sextant
