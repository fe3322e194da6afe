// COLMAP readers on hand-broken files: every failure is an InputError that says where and what.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>

#include "sextant/core/error.h"
#include "sextant/sfm/colmap.h"
#include "sextant/testing/data.h"
#include "sextant/testing/errors.h"

namespace sextant {
namespace {

namespace fs = std::filesystem;
using ::testing::AllOf;
using ::testing::AnyOf;
using ::testing::HasSubstr;
using testing::ScratchDir;

constexpr const char* kCameras = "# comment\n1 PINHOLE 100 80 50 51 50.5 40.5\n";
constexpr const char* kImages =
    "# IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
    "1 1 0 0 0 0 0 0 1 a.jpg\n"
    "10.5 20.5 1 30.5 40.5 -1\n"
    "2 2 0 0 0 1 0 0 1 b c.jpg\n"
    "\n";
constexpr const char* kPoints = "1 0 0 5 255 0 0 0.5 1 0\n";

using testing::InputErrorOf;

void WriteFile(const fs::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out << bytes;
}

fs::path WriteTextModel(const ScratchDir& scratch, const std::string& cameras,
                        const std::string& images, const std::string& points) {
  WriteFile(scratch / "cameras.txt", cameras);
  WriteFile(scratch / "images.txt", images);
  WriteFile(scratch / "points3D.txt", points);
  return scratch.path();
}

template <typename T>
void Append(std::string* bytes, T value) {
  char buffer[sizeof(T)];
  std::memcpy(buffer, &value, sizeof(T));
  bytes->append(buffer, sizeof(T));
}

TEST(ColmapText, ReadsAGoodModel) {
  const ScratchDir scratch;
  const Reconstruction rec = ReadColmap(WriteTextModel(scratch, kCameras, kImages, kPoints));
  ASSERT_EQ(rec.images.size(), 2u);
  const Image& a = rec.images.at(1);
  ASSERT_EQ(a.points2d.size(), 2u);
  EXPECT_EQ(a.points2d[0].xy, Eigen::Vector2d(10, 20));
  EXPECT_EQ(a.points2d[0].point3d_id, 1);
  EXPECT_EQ(a.points2d[1].point3d_id, -1);
  EXPECT_EQ(rec.images.at(2).name, "b c.jpg");
  EXPECT_TRUE(rec.images.at(2).points2d.empty());
  // The quaternion (2, 0, 0, 0) is normalized.
  EXPECT_DOUBLE_EQ(rec.images.at(2).cam_from_world.rotation.w(), 1.0);
  EXPECT_EQ(rec.cameras.at(1).cx, 50.0);
  EXPECT_EQ(rec.points.at(0).rgb, (Eigen::Matrix<std::uint8_t, 3, 1>(255, 0, 0)));
}

TEST(ColmapText, LastImageMayLackItsPointsLine) {
  Reconstruction rec;
  std::istringstream in("1 1 0 0 0 0 0 0 1 a.jpg");
  ReadColmapImagesText(in, "images.txt", &rec);
  ASSERT_EQ(rec.images.size(), 1u);
  EXPECT_TRUE(rec.images.at(1).points2d.empty());
}

TEST(ColmapText, MalformedLineNamesFileLineAndExpectation) {
  Reconstruction rec;
  std::istringstream in(
      "# header\n"
      "1 1 0 0 0 0 0 0 1 a.jpg\n"
      "\n"
      "2 1 0 abc 0 0 0 0 1 b.jpg\n");
  EXPECT_THAT(
      InputErrorOf([&] { ReadColmapImagesText(in, "model/images.txt", &rec); }),
      AllOf(HasSubstr("model/images.txt:4:"), HasSubstr("expected QY"), HasSubstr("'abc'")));
}

TEST(ColmapText, MissingNameIsReported) {
  Reconstruction rec;
  std::istringstream in("1 1 0 0 0 0 0 0 1\n\n");
  EXPECT_THAT(InputErrorOf([&] { ReadColmapImagesText(in, "images.txt", &rec); }),
              AllOf(HasSubstr("images.txt:1:"), HasSubstr("expected NAME")));
}

TEST(ColmapText, IncompletePointTriple) {
  Reconstruction rec;
  std::istringstream in("1 1 0 0 0 0 0 0 1 a.jpg\n1 2 -1 3 4\n");
  EXPECT_THAT(InputErrorOf([&] { ReadColmapImagesText(in, "images.txt", &rec); }),
              AllOf(HasSubstr("images.txt:2:"), HasSubstr("triples")));
}

TEST(ColmapText, NanIsRefused) {
  Reconstruction rec;
  std::istringstream cameras("1 PINHOLE 100 80 nan 50 50 40\n");
  EXPECT_THAT(InputErrorOf([&] { ReadColmapCamerasText(cameras, "cameras.txt", &rec); }),
              AllOf(HasSubstr("cameras.txt:1:"), HasSubstr("finite"), HasSubstr("'nan'")));
  std::istringstream points("\n1 0 inf 5 255 0 0 0.5\n");
  EXPECT_THAT(InputErrorOf([&] { ReadColmapPoints3DText(points, "points3D.txt", &rec); }),
              AllOf(HasSubstr("points3D.txt:2:"), HasSubstr("expected Y"), HasSubstr("'inf'")));
}

TEST(ColmapText, UnknownCameraModelIsNamed) {
  Reconstruction rec;
  std::istringstream in("1 FISHEYE_XYZ 100 80 1 2 3\n");
  EXPECT_THAT(InputErrorOf([&] { ReadColmapCamerasText(in, "cameras.txt", &rec); }),
              AllOf(HasSubstr("cameras.txt:1:"), HasSubstr("unknown camera model 'FISHEYE_XYZ'"),
                    HasSubstr("PINHOLE")));
  // A model of COLMAP's that Sextant does not represent is refused, never approximated.
  std::istringstream fov("1 FOV 100 80 50 50 50 40 0.9\n");
  EXPECT_THAT(
      InputErrorOf([&] { ReadColmapCamerasText(fov, "cameras.txt", &rec); }),
      AllOf(HasSubstr("cameras.txt:1:"), HasSubstr("camera model FOV is not one Sextant reads"),
            HasSubstr("OPENCV_FISHEYE (id 5)"), HasSubstr("image_undistorter")));
}

// Every model Sextant reads, written as text and as binary, reads back exactly.
TEST(ColmapModels, EveryCameraModelRoundTripsThroughTextAndBinary) {
  Reconstruction rec;
  std::uint32_t id = 1;
  for (CameraModel m :
       {CameraModel::kSimplePinhole, CameraModel::kPinhole, CameraModel::kSimpleRadial,
        CameraModel::kRadial, CameraModel::kOpenCV, CameraModel::kOpenCVFisheye,
        CameraModel::kFullOpenCV, CameraModel::kSimpleRadialFisheye, CameraModel::kRadialFisheye,
        CameraModel::kThinPrismFisheye}) {
    std::vector<double> params(static_cast<std::size_t>(CameraModelNumParams(m)));
    for (std::size_t i = 0; i < params.size(); ++i) {
      params[i] = 0.01 * static_cast<double>(i % 3) - 0.005 * static_cast<double>(i);
    }
    params[0] = 400.25;
    params[1] = params.size() > 3 && CameraModelParamNames(m).substr(0, 2) == "fx" ? 401.5 : 320.5;
    params[2] = params.size() > 3 && CameraModelParamNames(m).substr(0, 2) == "fx" ? 320.5 : 240.5;
    if (CameraModelParamNames(m).substr(0, 2) == "fx") params[3] = 240.5;
    rec.cameras[id++] = Camera::FromColmap(m, 640, 480, params);
  }
  const testing::ScratchDir dir;
  WriteColmapText(rec, dir / "text");
  WriteColmapBinary(rec, dir / "binary");
  for (const fs::path& folder : {dir / "text", dir / "binary"}) {
    const Reconstruction back = ReadColmap(folder);
    ASSERT_EQ(back.cameras.size(), rec.cameras.size()) << folder;
    for (const auto& [camera_id, camera] : rec.cameras) {
      EXPECT_EQ(back.cameras.at(camera_id), camera)
          << folder << " " << CameraModelName(camera.model);
    }
  }
}

TEST(ColmapText, FisheyeAndFullOpenCvCamerasAreRead) {
  Reconstruction rec;
  std::istringstream in(
      "1 OPENCV_FISHEYE 848 800 286 287 424 400 -0.008 0.043 -0.041 0.008\n"
      "2 FULL_OPENCV 640 480 517.3 516.5 319.1 255.8 0.26 -0.95 -0.005 0.003 1.16 0 0 0\n");
  ReadColmapCamerasText(in, "cameras.txt", &rec);
  EXPECT_EQ(rec.cameras.at(1).model, CameraModel::kOpenCVFisheye);
  EXPECT_EQ(rec.cameras.at(1).k4, 0.008);
  EXPECT_EQ(rec.cameras.at(1).cx, 423.5);
  EXPECT_EQ(rec.cameras.at(2).model, CameraModel::kFullOpenCV);
  EXPECT_EQ(rec.cameras.at(2).k3, 1.16);
}

TEST(ColmapText, WrongParameterCountIsRefused) {
  Reconstruction rec;
  std::istringstream in("\n\n3 OPENCV 100 80 1 2 3\n");
  EXPECT_THAT(InputErrorOf([&] { ReadColmapCamerasText(in, "cameras.txt", &rec); }),
              AllOf(HasSubstr("cameras.txt:3:"), HasSubstr("camera 3"), HasSubstr("8")));
}

TEST(ColmapText, BadSizeAndColourAndDuplicates) {
  Reconstruction rec;
  std::istringstream size("1 PINHOLE 0 80 1 1 1 1\n");
  EXPECT_THAT(InputErrorOf([&] { ReadColmapCamerasText(size, "cameras.txt", &rec); }),
              HasSubstr("positive WIDTH"));
  std::istringstream colour("1 0 0 5 256 0 0 0.5\n");
  EXPECT_THAT(InputErrorOf([&] { ReadColmapPoints3DText(colour, "points3D.txt", &rec); }),
              AllOf(HasSubstr("points3D.txt:1:"), HasSubstr("expected R (0-255)")));
  std::istringstream twice("1 PINHOLE 10 8 1 1 1 1\n1 PINHOLE 10 8 1 1 1 1\n");
  EXPECT_THAT(InputErrorOf([&] { ReadColmapCamerasText(twice, "cameras.txt", &rec); }),
              AllOf(HasSubstr("cameras.txt:2:"), HasSubstr("camera 1 appears twice")));
}

TEST(ColmapText, ZeroQuaternionIsRefused) {
  Reconstruction rec;
  std::istringstream in("1 0 0 0 0 0 0 0 1 a.jpg\n\n");
  EXPECT_THAT(InputErrorOf([&] { ReadColmapImagesText(in, "images.txt", &rec); }),
              AllOf(HasSubstr("images.txt:1:"), HasSubstr("zero norm")));
}

TEST(ColmapConsistency, ImageWithMissingCamera) {
  const ScratchDir scratch;
  const std::string images = "1 1 0 0 0 0 0 0 7 a.jpg\n\n";
  EXPECT_THAT(InputErrorOf([&] { ReadColmap(WriteTextModel(scratch, kCameras, images, "")); }),
              AllOf(HasSubstr(scratch.path().string()), HasSubstr("image 1 (a.jpg)"),
                    HasSubstr("camera 7")));
}

TEST(ColmapConsistency, TrackToMissingImage) {
  const ScratchDir scratch;
  const std::string points = "1 0 0 5 255 0 0 0.5 1 0 9 0\n";
  EXPECT_THAT(InputErrorOf([&] { ReadColmap(WriteTextModel(scratch, kCameras, kImages, points)); }),
              AllOf(HasSubstr("point 1"), HasSubstr("image 9")));
}

TEST(ColmapConsistency, TrackToMissing2DPoint) {
  const ScratchDir scratch;
  const std::string points = "1 0 0 5 255 0 0 0.5 1 0 1 2\n";
  EXPECT_THAT(InputErrorOf([&] { ReadColmap(WriteTextModel(scratch, kCameras, kImages, points)); }),
              AllOf(HasSubstr("2D point 2 of image 1"), HasSubstr("only 2 2D points")));
}

TEST(ColmapConsistency, TwoDPointToMissingPoint) {
  const ScratchDir scratch;
  const std::string images = "1 1 0 0 0 0 0 0 1 a.jpg\n10 20 1 30 40 5\n";
  EXPECT_THAT(InputErrorOf([&] { ReadColmap(WriteTextModel(scratch, kCameras, images, kPoints)); }),
              AllOf(HasSubstr("2D point 1 of image 1"), HasSubstr("point 5")));
}

TEST(ColmapConsistency, TwoDPointNotInTheTrack) {
  const ScratchDir scratch;
  const std::string images = "1 1 0 0 0 0 0 0 1 a.jpg\n10 20 1 30 40 1\n";
  EXPECT_THAT(InputErrorOf([&] { ReadColmap(WriteTextModel(scratch, kCameras, images, kPoints)); }),
              AllOf(HasSubstr("2D point 1 of image 1"), HasSubstr("does not list it")));
}

TEST(ColmapConsistency, TrackToAnotherPoints2DPoint) {
  const ScratchDir scratch;
  const std::string points = "1 0 0 5 255 0 0 0.5 1 0 1 1\n";
  EXPECT_THAT(InputErrorOf([&] { ReadColmap(WriteTextModel(scratch, kCameras, kImages, points)); }),
              HasSubstr("refers to point -1 instead"));
}

TEST(ColmapFolders, MissingOrEmptyOrIncomplete) {
  EXPECT_THAT(InputErrorOf([] { ReadColmap("/nonexistent/sextant/model"); }),
              AllOf(HasSubstr("/nonexistent/sextant/model"), HasSubstr("no such folder")));
  const ScratchDir scratch;
  EXPECT_THAT(InputErrorOf([&] { ReadColmap(scratch.path()); }),
              AllOf(HasSubstr(scratch.path().string()), HasSubstr("no COLMAP model")));
  WriteFile(scratch / "cameras.bin", "");
  EXPECT_THAT(InputErrorOf([&] { ReadColmap(scratch.path()); }),
              AllOf(HasSubstr("incomplete binary"), HasSubstr("images.bin, points3D.bin")));
  EXPECT_THAT(InputErrorOf([&] { ReadColmapText(scratch.path()); }),
              AllOf(HasSubstr("cameras.txt"), HasSubstr("cannot open")));
}

TEST(ColmapFolders, ParentWithZeroAndSparseIsAmbiguous) {
  const ScratchDir scratch;
  fs::create_directories(scratch / "0");
  fs::create_directories(scratch / "sparse_txt");
  EXPECT_THAT(InputErrorOf([&] { ReadColmap(scratch.path()); }), HasSubstr("holds both 0/"));
}

TEST(ColmapFolders, ParentWithZero) {
  const ScratchDir scratch;
  fs::create_directories(scratch / "0");
  WriteTextModel(scratch, kCameras, kImages, kPoints);
  for (const char* name : {"cameras.txt", "images.txt", "points3D.txt"}) {
    fs::rename(scratch / name, scratch / "0" / name);
  }
  const Reconstruction rec = ReadColmap(scratch.path());
  EXPECT_EQ(rec.source, "colmap-text " + (scratch.path() / "0").string());
}

class ColmapBinaryErrors : public ::testing::Test {
 protected:
  void SetUp() override {
    const ScratchDir scratch;
    Reconstruction rec = ReadColmap(WriteTextModel(scratch, kCameras, kImages, kPoints));
    WriteColmapBinary(rec, scratch / "bin");
    cameras_ = testing::ReadFile(scratch / "bin" / "cameras.bin");
    images_ = testing::ReadFile(scratch / "bin" / "images.bin");
    points_ = testing::ReadFile(scratch / "bin" / "points3D.bin");
  }
  std::string cameras_, images_, points_;
};

TEST_F(ColmapBinaryErrors, GoodFilesRead) {
  Reconstruction rec;
  std::istringstream cameras(cameras_), images(images_), points(points_);
  ReadColmapCamerasBinary(cameras, "cameras.bin", &rec);
  ReadColmapImagesBinary(images, "images.bin", &rec);
  ReadColmapPoints3DBinary(points, "points3D.bin", &rec);
  CheckColmapConsistency(rec, "model");
  EXPECT_EQ(rec.images.at(2).name, "b c.jpg");
  EXPECT_EQ(rec.images.at(1).points2d[1].xy, Eigen::Vector2d(30, 40));
}

TEST_F(ColmapBinaryErrors, TruncatedFile) {
  for (std::size_t cut : {std::size_t{3}, images_.size() / 2, images_.size() - 1}) {
    Reconstruction rec;
    std::istringstream in(images_.substr(0, cut));
    EXPECT_THAT(InputErrorOf([&] { ReadColmapImagesBinary(in, "images.bin", &rec); }),
                AllOf(HasSubstr("images.bin: byte offset"),
                      AnyOf(HasSubstr("file ends"), HasSubstr("truncated"))))
        << "cut at " << cut;
  }
  Reconstruction rec;
  std::istringstream in(points_.substr(0, points_.size() - 2));
  EXPECT_THAT(InputErrorOf([&] { ReadColmapPoints3DBinary(in, "points3D.bin", &rec); }),
              AllOf(HasSubstr("points3D.bin: byte offset"),
                    AnyOf(HasSubstr("file ends"), HasSubstr("truncated"))));
}

TEST_F(ColmapBinaryErrors, HugeCountsAreRefusedBeforeAllocating) {
  const auto start = std::chrono::steady_clock::now();
  {
    std::string bytes;
    Append<std::uint64_t>(&bytes, 1'000'000'000'000ull);
    bytes += cameras_.substr(8);
    Reconstruction rec;
    std::istringstream in(bytes);
    EXPECT_THAT(InputErrorOf([&] { ReadColmapCamerasBinary(in, "cameras.bin", &rec); }),
                AllOf(HasSubstr("cameras.bin: byte offset 0:"), HasSubstr("1000000000000"),
                      HasSubstr("cannot fit")));
  }
  {
    // One point whose track claims 10^12 elements.
    std::string bytes;
    Append<std::uint64_t>(&bytes, 1);
    Append<std::uint64_t>(&bytes, 1);
    for (int k = 0; k < 3; ++k) Append<double>(&bytes, 1.0);
    bytes += std::string(3, '\0');
    Append<double>(&bytes, 0.5);
    Append<std::uint64_t>(&bytes, 1'000'000'000'000ull);
    Append<std::uint32_t>(&bytes, 1);
    Append<std::uint32_t>(&bytes, 0);
    Reconstruction rec;
    std::istringstream in(bytes);
    EXPECT_THAT(InputErrorOf([&] { ReadColmapPoints3DBinary(in, "points3D.bin", &rec); }),
                AllOf(HasSubstr("byte offset 51:"), HasSubstr("track length of point 1"),
                      HasSubstr("cannot fit")));
  }
  {
    std::string bytes = images_;
    // The 2D point count of the first image sits after its fixed fields and "a.jpg\0".
    const std::size_t at = 8 + 4 + 7 * 8 + 4 + 6;
    const std::uint64_t huge = 1'000'000'000'000ull;
    std::memcpy(bytes.data() + at, &huge, sizeof(huge));
    Reconstruction rec;
    std::istringstream in(bytes);
    EXPECT_THAT(InputErrorOf([&] { ReadColmapImagesBinary(in, "images.bin", &rec); }),
                AllOf(HasSubstr("byte offset " + std::to_string(at)),
                      HasSubstr("2D points of image 1"), HasSubstr("cannot fit")));
  }
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(1));
}

TEST_F(ColmapBinaryErrors, UnknownModelIdAndNan) {
  {
    std::string bytes = cameras_;
    const std::int32_t model = 99;
    std::memcpy(bytes.data() + 12, &model, sizeof(model));
    Reconstruction rec;
    std::istringstream in(bytes);
    EXPECT_THAT(InputErrorOf([&] { ReadColmapCamerasBinary(in, "cameras.bin", &rec); }),
                AllOf(HasSubstr("byte offset 12:"), HasSubstr("unknown camera model id 99")));
  }
  {
    std::string bytes = cameras_;
    const std::int32_t fov = 7;
    std::memcpy(bytes.data() + 12, &fov, sizeof(fov));
    Reconstruction rec;
    std::istringstream in(bytes);
    EXPECT_THAT(InputErrorOf([&] { ReadColmapCamerasBinary(in, "cameras.bin", &rec); }),
                AllOf(HasSubstr("byte offset 12:"),
                      HasSubstr("camera model FOV is not one Sextant reads")));
  }
  {
    std::string bytes = cameras_;
    const double nan = std::numeric_limits<double>::quiet_NaN();
    std::memcpy(bytes.data() + 32, &nan, sizeof(nan));
    Reconstruction rec;
    std::istringstream in(bytes);
    EXPECT_THAT(InputErrorOf([&] { ReadColmapCamerasBinary(in, "cameras.bin", &rec); }),
                AllOf(HasSubstr("byte offset 32:"), HasSubstr("not finite")));
  }
  {
    std::string bytes = images_;
    const double inf = std::numeric_limits<double>::infinity();
    std::memcpy(bytes.data() + 8 + 4 + 8, &inf, sizeof(inf));  // qx of the first image
    Reconstruction rec;
    std::istringstream in(bytes);
    EXPECT_THAT(InputErrorOf([&] { ReadColmapImagesBinary(in, "images.bin", &rec); }),
                AllOf(HasSubstr("byte offset 20:"), HasSubstr("qx is not finite")));
  }
}

TEST_F(ColmapBinaryErrors, TrailingBytes) {
  Reconstruction rec;
  std::istringstream in(cameras_ + "xx");
  EXPECT_THAT(InputErrorOf([&] { ReadColmapCamerasBinary(in, "cameras.bin", &rec); }),
              AllOf(HasSubstr("byte offset 64:"), HasSubstr("2 unexpected bytes")));
}

}  // namespace
}  // namespace sextant
