// sextant-sift against known geometry and against OpenCV's SIFT. This executable links the shared
// operator-new counter to count allocations made on the test thread.
#include "sextant/features/sextant_sift.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

#include "sextant/core/error.h"
#include "sextant/features/extractor.h"
#include "sextant/image/gray_decoder.h"
#include "sextant/testing/alloc_counter.h"
#include "sextant/testing/data.h"
#include "sextant/testing/textured_image.h"

namespace sextant {
namespace {

ExtractorOptions SextantOptions(int first_octave = 0) {
  ExtractorOptions o;
  o.implementation = "sextant-sift";
  o.sextant_sift.first_octave = first_octave;
  return o;
}

// Grey background with Gaussian blobs (alternately dark and bright) of the given sigmas.
struct Blob {
  double x, y, sigma;
};
cv::Mat BlobImage(int width, int height, const std::vector<Blob>& blobs) {
  cv::Mat image(height, width, CV_8UC1);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      double v = 128;
      for (std::size_t i = 0; i < blobs.size(); ++i) {
        const Blob& b = blobs[i];
        const double r2 = (x - b.x) * (x - b.x) + (y - b.y) * (y - b.y);
        v += (i % 2 ? 100 : -100) * std::exp(-r2 / (2 * b.sigma * b.sigma));
      }
      image.at<std::uint8_t>(y, x) = cv::saturate_cast<std::uint8_t>(v);
    }
  }
  return image;
}

using testing::TexturedImage;

// A real photograph (the quarter-resolution fountain), 768x512.
cv::Mat RealImage() {
  const auto dir = testing::DataDir();
  if (dir.empty()) return {};
  return ReadGrayImage(dir / "strecha_fountain_P11_quarter" / "images" / "0000.jpg");
}

double AngleDifference(double a, double b) {
  double d = std::fmod(a - b, 360.0);
  if (d > 180) d -= 360;
  if (d < -180) d += 360;
  return d;
}

double DescriptorDistance(const std::uint8_t* a, const float* b) {
  double d = 0;
  for (int i = 0; i < kDescriptorSize; ++i) d += (a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(d);
}

TEST(SextantSiftTest, BlobsFoundAtTheirPositionAndScale) {
  const std::vector<Blob> blobs = {{60, 60, 3}, {190, 70, 5}, {80, 190, 7}, {200, 200, 4}};
  const cv::Mat image = BlobImage(260, 260, blobs);
  for (int first_octave : {0, -1, 1}) {
    SCOPED_TRACE(first_octave);
    Features f;
    SextantSiftExtractor(SextantOptions(first_octave)).Extract(image, &f);
    for (const Blob& b : blobs) {
      // A halved image starts at twice the scale: its smallest keypoints have a sigma of about
      // 3.6 px, so the blobs of sigma 3 and 4 (keypoints of 2.7 and 3.6) are below it.
      if (first_octave == 1 && b.sigma < 5) continue;
      SCOPED_TRACE(b.sigma);
      // The strongest keypoint near the blob: the blob itself.
      const Keypoint* best = nullptr;
      for (const Keypoint& k : f.keypoints) {
        if (std::hypot(k.x - b.x, k.y - b.y) < 3 && (!best || k.response > best->response)) {
          best = &k;
        }
      }
      ASSERT_NE(best, nullptr);
      // Halved, the position is found on a grid of 2 px, and the base's pixel centres are at
      // image coordinates 2x + 1/2: a shift of that half pixel would show here.
      const double tolerance = first_octave == 1 ? 0.15 : 0.1;
      EXPECT_NEAR(best->x, b.x, tolerance);
      EXPECT_NEAR(best->y, b.y, tolerance);
      // The DoG between sigma and k sigma (k = 2^(1/3)) stands for the normalised Laplacian at
      // about sigma sqrt(k), which peaks on a Gaussian blob of sigma s: the keypoint's sigma
      // is s / 2^(1/6). Its size (OpenCV's) is twice its sigma.
      EXPECT_NEAR(best->scale / (2 * b.sigma), std::pow(2.0, -1.0 / 6), 0.02);
    }
  }
}

TEST(SextantSiftTest, RotatingTheImageBy90DegreesAddsNinetyToOrientationsLikeOpenCv) {
  // 257 rows: the flipped row index 256 - y keeps the parity that decimation samples.
  const cv::Mat image = TexturedImage(240, 257, 7);
  cv::Mat rotated;
  cv::rotate(image, rotated, cv::ROTATE_90_CLOCKWISE);  // (x, y) -> (rows - 1 - y, x)
  auto mean_rotation = [&](const std::vector<Keypoint>& a, const std::vector<Keypoint>& b,
                           float tolerance, int* matched) {
    // A location can hold several keypoints (one per orientation peak, e.g. two 180 degrees
    // apart); p's counterpart is the one there turned by the nearest to +90. Which of them comes
    // first depends on the last bits of their responses, which differ between x86 and arm64.
    // Were the convention -90, most keypoints (those with one orientation) would find none.
    double sum = 0;
    *matched = 0;
    for (const Keypoint& p : a) {
      const float x = static_cast<float>(image.rows - 1) - p.y, y = p.x;
      double best = 1e9;
      for (const Keypoint& q : b) {
        if (std::hypot(q.x - x, q.y - y) < tolerance && std::abs(q.scale / p.scale - 1) < 0.05) {
          const double d = AngleDifference(q.orientation, p.orientation);
          if (std::abs(d - 90) < std::abs(best - 90)) best = d;
        }
      }
      if (std::abs(best - 90) < 5) {
        sum += best;
        ++*matched;
      }
    }
    return *matched ? sum / *matched : 0.0;
  };
  Features a, b;
  SextantSiftExtractor extractor(SextantOptions());
  extractor.Extract(image, &a);
  extractor.Extract(rotated, &b);
  int matched = 0;
  const double ours = mean_rotation(a.keypoints, b.keypoints, 0.3f, &matched);
  EXPECT_GT(matched, static_cast<int>(a.size()) / 2);
  EXPECT_NEAR(ours, 90, 1.0);

  // OpenCV's SIFT has the same convention (its keypoints sit 0.25 px right and down of the
  // true position, which the rotation turns into 0.5 px).
  auto to_keypoints = [](const std::vector<cv::KeyPoint>& cv_keypoints) {
    std::vector<Keypoint> out;
    for (const auto& k : cv_keypoints) out.push_back({k.pt.x, k.pt.y, k.size, k.angle, 0});
    return out;
  };
  std::vector<cv::KeyPoint> cv_a, cv_b;
  cv::SIFT::create()->detect(image, cv_a);
  cv::SIFT::create()->detect(rotated, cv_b);
  const double theirs = mean_rotation(to_keypoints(cv_a), to_keypoints(cv_b), 0.8f, &matched);
  EXPECT_GT(matched, 20);
  EXPECT_NEAR(theirs, 90, 5.0);
}

TEST(SextantSiftTest, DescriptorsHaveOpenCvBinLayout) {
  const cv::Mat image = RealImage();
  ASSERT_FALSE(image.empty());
  Features ours;
  SextantSiftExtractor(SextantOptions(-1)).Extract(image, &ours);
  std::vector<cv::KeyPoint> cv_keypoints;
  cv::Mat cv_descriptors;
  cv::SIFT::create()->detectAndCompute(image, cv::noArray(), cv_keypoints, cv_descriptors);
  // Co-located keypoints (OpenCV's sit 0.25 px right and down, from its doubling).
  std::vector<double> same, transposed;
  for (std::size_t i = 0; i < ours.size(); ++i) {
    const Keypoint& k = ours.keypoints[i];
    for (std::size_t j = 0; j < cv_keypoints.size(); ++j) {
      const cv::KeyPoint& c = cv_keypoints[j];
      if (std::hypot(c.pt.x - 0.25 - k.x, c.pt.y - 0.25 - k.y) > 0.3 ||
          std::abs(c.size / k.scale - 1) > 0.05 ||
          std::abs(AngleDifference(c.angle, k.orientation)) > 3) {
        continue;
      }
      const float* theirs = cv_descriptors.ptr<float>(static_cast<int>(j));
      same.push_back(DescriptorDistance(ours.descriptors.data() + i * kDescriptorSize, theirs));
      // The spatial bins transposed: a layout error would look like this.
      std::uint8_t t[kDescriptorSize];
      for (int r = 0; r < 4; ++r) {
        for (int c2 = 0; c2 < 4; ++c2) {
          for (int o = 0; o < 8; ++o) {
            t[(c2 * 4 + r) * 8 + o] = ours.descriptors[i * kDescriptorSize + (r * 4 + c2) * 8 + o];
          }
        }
      }
      transposed.push_back(DescriptorDistance(t, theirs));
      break;
    }
  }
  ASSERT_GT(same.size(), 300u);
  std::sort(same.begin(), same.end());
  std::sort(transposed.begin(), transposed.end());
  // Descriptors have norm 512: the same layout is close (median measured 34), a transposed one
  // is not (445).
  EXPECT_LT(same[same.size() / 2], 60);
  EXPECT_GT(transposed[transposed.size() / 2], 250);
}

// Share of a's keypoints (inside b after the warp) with a keypoint of b within 1.5 px at a
// scale within 20% of the warped scale.
double Repeatability(const Features& a, const Features& b, const cv::Matx23d& warp, double scale,
                     cv::Size size_b) {
  int inside = 0, repeated = 0;
  for (const Keypoint& p : a.keypoints) {
    const double x = warp(0, 0) * p.x + warp(0, 1) * p.y + warp(0, 2);
    const double y = warp(1, 0) * p.x + warp(1, 1) * p.y + warp(1, 2);
    if (x < 10 || y < 10 || x > size_b.width - 11 || y > size_b.height - 11) continue;
    ++inside;
    for (const Keypoint& q : b.keypoints) {
      if (std::hypot(q.x - x, q.y - y) < 1.5 && std::abs(q.scale / (p.scale * scale) - 1) < 0.2) {
        ++repeated;
        break;
      }
    }
  }
  return inside ? static_cast<double>(repeated) / inside : 0;
}

TEST(SextantSiftTest, RepeatableUnderASimilarityWarp) {
  const cv::Mat image = RealImage();
  ASSERT_FALSE(image.empty());
  // 20 degrees and 0.8x about the centre; pixel centres map by the same matrix.
  const double scale = 0.8;
  const cv::Matx23d warp = cv::getRotationMatrix2D(
      {static_cast<float>(image.cols) / 2, static_cast<float>(image.rows) / 2}, 20, scale);
  cv::Mat warped;
  cv::warpAffine(image, warped, warp, image.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  SextantSiftExtractor extractor(SextantOptions());
  Features a, b;
  extractor.Extract(image, &a);
  extractor.Extract(warped, &b);
  const double ours = Repeatability(a, b, warp, scale, warped.size());
  // Measured 0.571 (first octave -1: 0.461, OpenCV's SIFT: 0.488).
  EXPECT_GT(ours, 0.50);
}

TEST(SextantSiftTest, SameImageGivesTheSameFeaturesStrongestFirst) {
  const cv::Mat image = TexturedImage(320, 240, 3);
  Features a, b, c;
  SextantSiftExtractor first(SextantOptions()), second(SextantOptions());
  first.Extract(image, &a);
  first.Extract(TexturedImage(320, 240, 4), &c);  // another image in between
  first.Extract(image, &b);
  ASSERT_GT(a.size(), 100u);
  EXPECT_EQ(a.descriptors, b.descriptors);
  second.Extract(image, &c);
  EXPECT_EQ(a.descriptors, c.descriptors);
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a.keypoints[i].x, c.keypoints[i].x);
    EXPECT_EQ(a.keypoints[i].orientation, c.keypoints[i].orientation);
    if (i > 0) {
      EXPECT_GE(a.keypoints[i - 1].response, a.keypoints[i].response);
    }
  }
}

TEST(SextantSiftTest, MaxFeaturesKeepsTheStrongest) {
  const cv::Mat image = TexturedImage(320, 240, 5);
  Features all, capped;
  SextantSiftExtractor(SextantOptions()).Extract(image, &all);
  ExtractorOptions o = SextantOptions();
  o.max_features = 50;
  SextantSiftExtractor(o).Extract(image, &capped);
  ASSERT_GT(all.size(), 50u);
  ASSERT_EQ(capped.size(), 50u);
  for (std::size_t i = 0; i < 50; ++i) EXPECT_EQ(capped.keypoints[i].x, all.keypoints[i].x);
  EXPECT_TRUE(
      std::equal(capped.descriptors.begin(), capped.descriptors.end(), all.descriptors.begin()));
}

TEST(SextantSiftTest, SecondExtractOfTheSameSizeAllocatesNothing) {
  const cv::Mat image = TexturedImage(640, 480, 9);
  for (int first_octave : {0, -1, 1}) {
    SextantSiftExtractor extractor(SextantOptions(first_octave));
    Features features;
    extractor.Extract(image, &features);
    ASSERT_GT(features.size(), 100u);
    features.keypoints.reserve(2 * features.size());
    features.descriptors.reserve(2 * features.descriptors.size());
    std::uint64_t allocations = 0;
    {
      const testing::ThreadAllocations count;
      extractor.Extract(image, &features);
      allocations = count.count();
    }
    EXPECT_EQ(allocations, 0u) << "first_octave " << first_octave;
  }
}

// Threads split the blurs by rows and the descriptors by keypoints: the features must be those
// of one thread, bit for bit, whatever the split (odd sizes, both first octaves, a real image).
TEST(SextantSiftTest, ThreadsGiveExactlyTheFeaturesOfOne) {
  std::vector<cv::Mat> images = {TexturedImage(640, 480, 11), TexturedImage(333, 251, 12)};
  const cv::Mat real = RealImage();
  ASSERT_FALSE(real.empty()) << "SEXTANT_DATA is not set: the real image is missing";
  images.push_back(real);
  for (int first_octave : {0, -1, 1}) {
    SextantSiftExtractor one(SextantOptions(first_octave));
    for (int threads : {2, 3}) {
      ExtractorOptions o = SextantOptions(first_octave);
      o.sextant_sift.threads = threads;
      SextantSiftExtractor many(o);
      for (std::size_t i = 0; i < images.size(); ++i) {
        Features a, b;
        one.Extract(images[i], &a);
        many.Extract(images[i], &b);
        ASSERT_GT(a.size(), 50u);
        ASSERT_EQ(a.size(), b.size()) << "image " << i << ", " << threads << " threads";
        EXPECT_EQ(a.descriptors, b.descriptors) << "image " << i << ", " << threads << " threads";
        for (std::size_t k = 0; k < a.size(); ++k) {
          ASSERT_EQ(a.keypoints[k].x, b.keypoints[k].x);
          ASSERT_EQ(a.keypoints[k].y, b.keypoints[k].y);
          ASSERT_EQ(a.keypoints[k].scale, b.keypoints[k].scale);
          ASSERT_EQ(a.keypoints[k].orientation, b.keypoints[k].orientation);
          ASSERT_EQ(a.keypoints[k].response, b.keypoints[k].response);
        }
      }
    }
  }
}

// With helper threads, no thread allocates either (the count is the whole process's).
TEST(SextantSiftTest, SecondExtractWithThreadsAllocatesNothing) {
  const cv::Mat image = TexturedImage(640, 480, 9);
  ExtractorOptions o = SextantOptions();
  o.sextant_sift.threads = 2;
  SextantSiftExtractor extractor(o);
  Features features;
  extractor.Extract(image, &features);
  features.keypoints.reserve(2 * features.size());
  features.descriptors.reserve(2 * features.descriptors.size());
  const std::uint64_t before = testing::AllocationCount();
  for (int i = 0; i < 5; ++i) extractor.Extract(image, &features);
  EXPECT_EQ(testing::AllocationCount() - before, 0u);
  o.sextant_sift.threads = 0;
  EXPECT_THROW(SextantSiftExtractor{o}, InputError);
}

TEST(SextantSiftTest, EmptyTinyAndWrongTypeImages) {
  SextantSiftExtractor extractor(SextantOptions());
  Features f;
  extractor.Extract(TexturedImage(100, 80, 1), &f);
  ASSERT_GT(f.size(), 0u);
  extractor.Extract(cv::Mat(), &f);
  EXPECT_EQ(f.size(), 0u);
  EXPECT_TRUE(f.descriptors.empty());
  for (const cv::Size size : {cv::Size(1, 1), cv::Size(15, 300), cv::Size(300, 15)}) {
    extractor.Extract(cv::Mat(size, CV_8UC1, cv::Scalar(7)), &f);
    EXPECT_EQ(f.size(), 0u);
  }
  // The smallest accepted size runs (a flat image has nothing to find).
  extractor.Extract(cv::Mat(16, 16, CV_8UC1, cv::Scalar(7)), &f);
  EXPECT_EQ(f.size(), 0u);
  extractor.Extract(TexturedImage(17, 23, 2), &f);
  for (const int type : {CV_32FC1, CV_8UC3, CV_16UC1}) {
    try {
      extractor.Extract(cv::Mat(64, 64, type, cv::Scalar::all(0)), &f);
      FAIL() << "no error for type " << type;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("CV_8UC1"), std::string::npos) << e.what();
    }
  }
  // A region of interest (row step larger than the width) is read as its own image.
  const cv::Mat big = TexturedImage(200, 160, 3);
  const cv::Mat roi = big(cv::Rect(20, 10, 150, 120));
  Features from_roi, from_copy;
  extractor.Extract(roi, &from_roi);
  extractor.Extract(roi.clone(), &from_copy);
  EXPECT_EQ(from_roi.descriptors, from_copy.descriptors);
}

TEST(SextantSiftTest, OptionsAndIdentity) {
  ExtractorOptions o = SextantOptions();
  o.sextant_sift.first_octave = 2;
  try {
    o.Check();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("first_octave"), std::string::npos);
  }
  EXPECT_THROW(CreateFeatureExtractor(o), InputError);
  o = SextantOptions();
  o.contrast_threshold = -1;
  EXPECT_THROW(SextantSiftExtractor{o}, InputError);

  const ExtractorInfo zero = CreateFeatureExtractor(SextantOptions(0))->Info();
  const ExtractorInfo doubled = CreateFeatureExtractor(SextantOptions(-1))->Info();
  EXPECT_EQ(zero.name, "sextant-sift");
  EXPECT_EQ(zero.version, kSextantSiftVersion);
  EXPECT_NE(zero, doubled);
  EXPECT_NE(zero, CreateFeatureExtractor({})->Info());  // opencv-sift
  ExtractorOptions root = SextantOptions();
  root.normalization = DescriptorNormalization::kRootSift;
  EXPECT_NE(CreateFeatureExtractor(root)->Info(), zero);
  ExtractorOptions capped = SextantOptions();
  capped.max_features = 10;
  EXPECT_EQ(CreateFeatureExtractor(capped)->Info(), zero);
  // The factory gives the same features as the class.
  const cv::Mat image = TexturedImage(160, 120, 8);
  Features a, b;
  CreateFeatureExtractor(SextantOptions())->Extract(image, &a);
  SextantSiftExtractor(SextantOptions()).Extract(image, &b);
  EXPECT_EQ(a.descriptors, b.descriptors);
}

TEST(SextantSiftTest, RootSiftOption) {
  ExtractorOptions o = SextantOptions();
  o.normalization = DescriptorNormalization::kRootSift;
  const cv::Mat image = TexturedImage(160, 120, 6);
  Features sift, root;
  SextantSiftExtractor(SextantOptions()).Extract(image, &sift);
  SextantSiftExtractor(o).Extract(image, &root);
  ASSERT_EQ(sift.size(), root.size());
  ASSERT_GT(sift.size(), 0u);
  std::uint8_t expected[kDescriptorSize];
  RootSiftFromSift(sift.descriptors.data(), expected);
  EXPECT_TRUE(std::equal(expected, expected + kDescriptorSize, root.descriptors.begin()));
}

}  // namespace
}  // namespace sextant
