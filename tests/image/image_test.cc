// GrayDecoder against OpenCV's imgcodecs, which decoded every replayed frame and training image
// before: the same pixels for PNG (libpng here) and JPEG (turbojpeg), the other formats through
// the plugin, and a clear status for every bad file.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "sextant/core/error.h"
#include "sextant/image/gray.h"
#include "sextant/image/gray_decoder.h"
#include "sextant/image/image_files.h"
#include "sextant/image/opencv_codecs.h"
#include "sextant/testing/data.h"
#include "sextant/testing/images.h"

namespace sextant {
namespace {

using ::testing::HasSubstr;
using testing::ScratchDir;

// A textured colour test image: gradients and a few shapes in each channel.
cv::Mat TestImage(int width, int height) {
  cv::Mat bgr(height, width, CV_8UC3);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      bgr.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<std::uint8_t>((x * 7 + y) & 255),
                                          static_cast<std::uint8_t>((y * 5) & 255),
                                          static_cast<std::uint8_t>((x * y) & 255));
    }
  }
  cv::circle(bgr, {width / 2, height / 2}, height / 4, {10, 200, 90}, -1);
  return bgr;
}

std::vector<std::uint8_t> Encode(const std::string& extension, const cv::Mat& image,
                                 const std::vector<int>& params = {}) {
  std::vector<std::uint8_t> bytes;
  EXPECT_TRUE(cv::imencode(extension, image, bytes, params)) << extension;
  return bytes;
}

// What the replay did before: imdecode(IMREAD_ANYCOLOR), then ToGray.
cv::Mat OpenCvGray(const std::vector<std::uint8_t>& bytes) {
  const cv::Mat decoded = cv::imdecode(bytes, cv::IMREAD_ANYCOLOR);
  cv::Mat gray;
  EXPECT_TRUE(ToGray(decoded, &gray));
  return gray;
}

cv::Mat Decoded(GrayDecoder* decoder, const std::vector<std::uint8_t>& bytes,
                DecodeStatus expected = DecodeStatus::kOk) {
  cv::Mat gray;
  const char* why = "";
  cv::Size size;
  EXPECT_EQ(decoder->Decode(bytes.data(), bytes.size(), 0, 0, &gray, &why, &size), expected) << why;
  return gray;
}

bool Same(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::countNonZero(a != b) == 0;
}

TEST(GrayDecoderTest, PngDecodesAsOpenCvDid) {
  GrayDecoder decoder;
  const cv::Mat bgr = TestImage(64, 48);
  cv::Mat grey, bgra, grey16, bgr16;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  cv::cvtColor(bgr, bgra, cv::COLOR_BGR2BGRA);
  bgra.forEach<cv::Vec4b>([](cv::Vec4b& p, const int* at) { p[3] = static_cast<uchar>(at[1]); });
  grey.convertTo(grey16, CV_16U, 257.0, 3);
  bgr.convertTo(bgr16, CV_16UC3, 250.0, 11);
  const std::vector<std::pair<const char*, std::vector<std::uint8_t>>> cases = {
      {"grey", Encode(".png", grey)},
      {"bgr", Encode(".png", bgr)},
      {"bgra", Encode(".png", bgra)},
      {"grey 16 bit", Encode(".png", grey16)},
      {"bgr 16 bit", Encode(".png", bgr16)},
      {"1 bit", Encode(".png", grey > 128, {cv::IMWRITE_PNG_BILEVEL, 1})},
  };
  for (const auto& [name, bytes] : cases) {
    SCOPED_TRACE(name);
    const cv::Mat ours = Decoded(&decoder, bytes);
    EXPECT_EQ(ours.type(), CV_8UC1);
    EXPECT_TRUE(Same(ours, OpenCvGray(bytes)));
  }
}

TEST(GrayDecoderTest, JpegDecodesAsImreadGrayscaleDoes) {
  GrayDecoder decoder;
  for (const bool colour : {true, false}) {
    SCOPED_TRACE(colour ? "colour" : "grey");
    cv::Mat image = TestImage(80, 60);
    if (!colour) cv::cvtColor(image, image, cv::COLOR_BGR2GRAY);
    const std::vector<std::uint8_t> bytes = Encode(".jpg", image, {cv::IMWRITE_JPEG_QUALITY, 90});
    EXPECT_TRUE(Same(Decoded(&decoder, bytes), cv::imdecode(bytes, cv::IMREAD_GRAYSCALE)));
  }
}

TEST(GrayDecoderTest, OtherFormatsGoThroughThePlugin) {
  std::string error;
  ASSERT_NE(LoadOpenCvCodecs(&error), nullptr) << error;
  GrayDecoder decoder;
  const cv::Mat bgr = TestImage(40, 30);
  cv::Mat grey;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  for (const char* extension : {".bmp", ".ppm", ".pgm", ".tif", ".webp"}) {
    SCOPED_TRACE(extension);
    const cv::Mat& image = std::string(extension) == ".pgm" ? grey : bgr;
    std::vector<int> params;
    if (std::string(extension) == ".webp") params = {cv::IMWRITE_WEBP_QUALITY, 101};  // lossless
    const std::vector<std::uint8_t> bytes = Encode(extension, image, params);
    EXPECT_TRUE(Same(Decoded(&decoder, bytes), OpenCvGray(bytes)));
  }
}

TEST(GrayDecoderTest, BadBytesAndWrongSizesHaveTheirStatus) {
  GrayDecoder decoder;
  const cv::Mat bgr = TestImage(64, 48);
  for (const char* extension : {".png", ".jpg"}) {
    SCOPED_TRACE(extension);
    const std::vector<std::uint8_t> bytes = Encode(extension, bgr);
    cv::Mat gray;
    const char* why = "";
    cv::Size size;
    EXPECT_EQ(decoder.Decode(bytes.data(), bytes.size(), 32, 48, &gray, &why, &size),
              DecodeStatus::kSize);
    EXPECT_EQ(size, cv::Size(64, 48));
    // Truncated: the header is fine, the pixels are not all there.
    EXPECT_EQ(decoder.Decode(bytes.data(), bytes.size() * 2 / 3, 0, 0, &gray, &why, &size),
              DecodeStatus::kCorrupt);
    EXPECT_THAT(why, HasSubstr(std::string(extension) == ".png" ? "PNG" : "JPEG"));
    // A damaged header.
    std::vector<std::uint8_t> damaged = bytes;
    for (std::size_t i = 12; i < 40; ++i) damaged[i] ^= 0x5A;
    EXPECT_EQ(decoder.Decode(damaged.data(), damaged.size(), 0, 0, &gray, &why, &size),
              DecodeStatus::kCorrupt);
  }
  const std::vector<std::uint8_t> junk(500, 7);
  cv::Mat gray;
  const char* why = "";
  cv::Size size;
  EXPECT_EQ(decoder.Decode(junk.data(), junk.size(), 0, 0, &gray, &why, &size),
            DecodeStatus::kCorrupt);
}

// A header that asks for more than the limit is refused before any allocation, and the text
// says so: 40000 x 40000 is not "corrupt". Just under the limit, the same forged file is what it
// is: a header without its pixels.
TEST(GrayDecoderTest, AnOversizedImageIsRefusedWithItsSize) {
  GrayDecoder decoder;
  cv::Mat gray;
  const char* why = "";
  cv::Size size;
  const std::vector<std::uint8_t> bomb = testing::PngClaimingSize(40000, 40000);
  ASSERT_LT(bomb.size(), 100u);
  EXPECT_EQ(decoder.Decode(bomb.data(), bomb.size(), 0, 0, &gray, &why, &size),
            DecodeStatus::kTooLarge);
  EXPECT_EQ(size, cv::Size(40000, 40000));
  EXPECT_EQ(DecodeFailureText(DecodeStatus::kTooLarge, why, size),
            "40000 x 40000 is over the limit of 268435456 pixels");
  EXPECT_TRUE(gray.empty());
  // Over a million pixels a side (libpng's own default limit) but few pixels in all.
  const std::vector<std::uint8_t> thin = testing::PngClaimingSize(2'000'000, 1);
  EXPECT_EQ(decoder.Decode(thin.data(), thin.size(), 0, 0, &gray, &why, &size),
            DecodeStatus::kCorrupt);
  EXPECT_EQ(size, cv::Size(2'000'000, 1));
  EXPECT_THAT(DecodeFailureText(DecodeStatus::kCorrupt, why, size),
              HasSubstr("cannot decode the image: corrupt PNG data"));
  // Also when a size is expected (a replay's frames after the first).
  EXPECT_EQ(decoder.Decode(bomb.data(), bomb.size(), 640, 480, &gray, &why, &size),
            DecodeStatus::kTooLarge);
  EXPECT_EQ(DecodeFailureText(DecodeStatus::kSize, why, cv::Size(64, 48), 640, 480),
            "the image is 64 x 48, expected 640 x 480");
}

// A camera's decoder lives as long as the stream: one damaged frame must not spoil the frames
// after it. A Huffman table damaged in transfer left libjpeg-turbo's handle failing every later
// header ("Bogus Huffman table definition"), which ended an MJPEG camera's stream for good;
// found by the arm64 run, whose encoder put the fake camera's damage on that table.
TEST(GrayDecoderTest, AGoodFrameDecodesAfterADamagedOne) {
  GrayDecoder decoder;
  const cv::Mat bgr = TestImage(64, 48);
  const std::vector<std::uint8_t> good = Encode(".jpg", bgr);
  std::vector<std::vector<std::uint8_t>> damaged;
  // Every DHT segment (FF C4) with its 16 code counts overstated: more codes than fit.
  for (std::size_t i = 0; i + 21 < good.size(); ++i) {
    if (good[i] != 0xFF || good[i + 1] != 0xC4) continue;
    std::vector<std::uint8_t> bad = good;
    std::memset(bad.data() + i + 5, 0xFF, 16);
    damaged.push_back(bad);
  }
  ASSERT_FALSE(damaged.empty()) << "no Huffman table in the JPEG";
  // Cut short, and garbage in the middle of what is left (as a USB transfer error leaves it).
  std::vector<std::uint8_t> cut(good.begin(), good.begin() + good.size() / 2);
  std::memset(cut.data() + cut.size() / 2, 0xA5, 32);
  damaged.push_back(cut);
  for (std::size_t k = 0; k < damaged.size(); ++k) {
    SCOPED_TRACE(k);
    cv::Mat gray;
    const char* why = "";
    cv::Size size;
    EXPECT_EQ(decoder.Decode(damaged[k].data(), damaged[k].size(), 0, 0, &gray, &why, &size),
              DecodeStatus::kCorrupt);
    why = "";
    EXPECT_EQ(decoder.Decode(good.data(), good.size(), 64, 48, &gray, &why, &size),
              DecodeStatus::kOk)
        << why;
  }
}

TEST(GrayDecoderTest, FilesMissingEmptyOrFineAndTheOutputIsReused) {
  ScratchDir dir;
  GrayDecoder decoder;
  cv::Mat gray;
  const char* why = "";
  cv::Size size;
  EXPECT_EQ(decoder.ReadFile((dir / "none.png").string(), 0, 0, &gray, &why, &size),
            DecodeStatus::kMissing);
  EXPECT_STREQ(why, "file not found");
  EXPECT_EQ(decoder.ReadFile(dir.path().string(), 0, 0, &gray, &why, &size),
            DecodeStatus::kMissing);
  testing::WriteBytes(dir / "empty.png", {});
  EXPECT_EQ(decoder.ReadFile((dir / "empty.png").string(), 0, 0, &gray, &why, &size),
            DecodeStatus::kCorrupt);
  EXPECT_STREQ(why, "zero-byte file");

  for (const char* name : {"a.png", "a.jpg"}) {
    SCOPED_TRACE(name);
    ASSERT_TRUE(cv::imwrite((dir / name).string(), TestImage(64, 48)));
    ASSERT_EQ(decoder.ReadFile((dir / name).string(), 64, 48, &gray, &why, &size),
              DecodeStatus::kOk);
    const std::uint8_t* pixels = gray.data;
    ASSERT_EQ(decoder.ReadFile((dir / name).string(), 64, 48, &gray, &why, &size),
              DecodeStatus::kOk);
    EXPECT_EQ(gray.data, pixels) << "a frame of the same size decodes into the same buffer";
  }
}

TEST(ReadGrayImageTest, NamesTheFile) {
  ScratchDir dir;
  try {
    ReadGrayImage(dir / "missing.png");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("missing.png"));
    EXPECT_THAT(e.what(), HasSubstr("not found"));
  }
  testing::WriteBytes(dir / "junk.jpg", std::vector<std::uint8_t>(100, 0xFF));
  EXPECT_THROW(ReadGrayImage(dir / "junk.jpg"), InputError);
  ASSERT_TRUE(cv::imwrite((dir / "ok.png").string(), TestImage(40, 20)));
  EXPECT_EQ(ReadGrayImage(dir / "ok.png").size(), cv::Size(40, 20));
}

TEST(ImageFilesTest, OneListOfExtensions) {
  EXPECT_TRUE(IsImageFile("a/b.PNG"));
  EXPECT_TRUE(IsImageFile("x.jpeg"));
  EXPECT_TRUE(IsImageFile("x.webp"));
  EXPECT_FALSE(IsImageFile("x.txt"));
  EXPECT_FALSE(IsImageFile("png"));
  EXPECT_FALSE(IsImageFile("x."));
  EXPECT_EQ(ImageExtensionList(), "png jpg jpeg pgm ppm bmp tif tiff webp");
}

TEST(ToGrayTest, AcceptsGreyBgrAndBgraOnly) {
  cv::Mat gray;
  EXPECT_TRUE(ToGray(cv::Mat(4, 4, CV_8UC3, cv::Scalar(10, 20, 30)), &gray));
  EXPECT_EQ(gray.type(), CV_8UC1);
  EXPECT_FALSE(ToGray(cv::Mat(4, 4, CV_16UC1), &gray));
  EXPECT_FALSE(ToGray(cv::Mat(4, 4, CV_8UC2), &gray));
}

// Without the plugin, the error says which file was tried. In a fresh process: the plugin is
// loaded once per process.
TEST(OpenCvCodecsDeathTest, AMissingPluginIsExplained) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(
      {
        setenv("SEXTANT_OPENCV_CODECS", "/nonexistent/libsextant_opencv_codecs.so", 1);
        std::string error;
        const bool loaded = LoadOpenCvCodecs(&error) != nullptr;
        std::fprintf(stderr, "%s\n", error.c_str());
        std::exit(loaded ? 1 : 0);
      },
      ::testing::ExitedWithCode(0),
      "OpenCV codecs plugin.*/nonexistent/libsextant_opencv_codecs.so \\(missing\\)");
}

}  // namespace
}  // namespace sextant
