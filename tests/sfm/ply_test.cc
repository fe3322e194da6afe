// PLY reader and writer, and replacing a model's points with a cloud.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstring>
#include <limits>
#include <sstream>
#include <string>

#include "sextant/core/error.h"
#include "sextant/sfm/ply.h"
#include "sextant/testing/data.h"
#include "sextant/testing/errors.h"

namespace sextant {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using testing::ScratchDir;
using Rgb = Eigen::Matrix<std::uint8_t, 3, 1>;

template <typename T>
void Append(std::string* bytes, T value) {
  char buffer[sizeof(T)];
  std::memcpy(buffer, &value, sizeof(T));
  bytes->append(buffer, sizeof(T));
}

using testing::InputErrorOf;

PointCloud Parse(const std::string& bytes, const std::string& name = "cloud.ply") {
  std::istringstream in(bytes);
  return ReadPly(in, name);
}

// Two vertices with an extra float property between the position and the normal, and a face
// element after the vertices.
std::string AsciiFull() {
  return "ply\r\n"
         "format ascii 1.0\n"
         "comment made by hand\n"
         "element vertex 2\n"
         "property float x\nproperty float y\nproperty float z\n"
         "property float confidence\n"
         "property float nx\nproperty float ny\nproperty float nz\n"
         "property uchar red\nproperty uchar green\nproperty uchar blue\n"
         "element face 1\n"
         "property list uchar int vertex_indices\n"
         "end_header\n"
         "1 2 3 0.5 0 0 1 255 128 0\n"
         "-1.5 0.25 7 0.9 0 1 0 1 2 3\n"
         "3 0 1 1\n";
}

std::string BinaryFull(bool doubles) {
  std::string bytes = std::string("ply\nformat binary_little_endian 1.0\nelement vertex 2\n") +
                      (doubles ? "property double x\nproperty double y\nproperty double z\n"
                               : "property float x\nproperty float y\nproperty float z\n") +
                      "property float confidence\n"
                      "property float nx\nproperty float ny\nproperty float nz\n"
                      "property uchar red\nproperty uchar green\nproperty uchar blue\n"
                      "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  const float vertices[2][7] = {{1, 2, 3, 0.5f, 0, 0, 1}, {-1.5f, 0.25f, 7, 0.9f, 0, 1, 0}};
  const std::uint8_t colors[2][3] = {{255, 128, 0}, {1, 2, 3}};
  for (int v = 0; v < 2; ++v) {
    for (int k = 0; k < 3; ++k) {
      if (doubles) {
        Append<double>(&bytes, vertices[v][k]);
      } else {
        Append<float>(&bytes, vertices[v][k]);
      }
    }
    for (int k = 3; k < 7; ++k) Append<float>(&bytes, vertices[v][k]);
    for (int k = 0; k < 3; ++k) Append<std::uint8_t>(&bytes, colors[v][k]);
  }
  bytes += "face bytes are ignored";
  return bytes;
}

void ExpectFull(const PointCloud& cloud) {
  ASSERT_EQ(cloud.positions.size(), 2u);
  EXPECT_EQ(cloud.positions[0], Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(cloud.positions[1], Eigen::Vector3d(-1.5, 0.25, 7));
  ASSERT_EQ(cloud.normals.size(), 2u);
  EXPECT_EQ(cloud.normals[0], Eigen::Vector3d(0, 0, 1));
  EXPECT_EQ(cloud.normals[1], Eigen::Vector3d(0, 1, 0));
  ASSERT_EQ(cloud.colors.size(), 2u);
  EXPECT_EQ(cloud.colors[0], Rgb(255, 128, 0));
  EXPECT_EQ(cloud.colors[1], Rgb(1, 2, 3));
}

TEST(Ply, AsciiAndBinaryGiveTheSameValues) {
  ExpectFull(Parse(AsciiFull()));
  ExpectFull(Parse(BinaryFull(false)));
  ExpectFull(Parse(BinaryFull(true)));
}

TEST(Ply, PositionsOnly) {
  const PointCloud ascii = Parse(
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty double x\nproperty double y\n"
      "property double z\nend_header\n0 0 0\n1 0 0\n0.125 2 -3\n");
  std::string binary =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty double x\n"
      "property double y\nproperty double z\nend_header\n";
  for (double v : {0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.125, 2.0, -3.0}) Append<double>(&binary, v);
  for (const PointCloud& cloud : {ascii, Parse(binary)}) {
    ASSERT_EQ(cloud.positions.size(), 3u);
    EXPECT_EQ(cloud.positions[2], Eigen::Vector3d(0.125, 2, -3));
    EXPECT_TRUE(cloud.normals.empty());
    EXPECT_TRUE(cloud.colors.empty());
  }
}

TEST(Ply, HeaderErrors) {
  EXPECT_THAT(InputErrorOf([] { Parse("plx\n"); }),
              AllOf(HasSubstr("cloud.ply:1:"), HasSubstr("expected 'ply'")));
  EXPECT_THAT(InputErrorOf([] {
                Parse(
                    "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                    "property float y\nend_header\n1 2\n");
              }),
              AllOf(HasSubstr("cloud.ply:3:"), HasSubstr("no property 'z'")));
  EXPECT_THAT(InputErrorOf([] {
                Parse(
                    "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                    "property float y\nproperty float z\nproperty float nx\nend_header\n1 2 3 "
                    "4\n");
              }),
              HasSubstr("no property 'ny'"));
  EXPECT_THAT(InputErrorOf([] {
                Parse("ply\nformat binary_big_endian 1.0\nelement vertex 0\nend_header\n");
              }),
              AllOf(HasSubstr("cloud.ply:2:"), HasSubstr("binary_big_endian")));
  EXPECT_THAT(InputErrorOf([] {
                Parse(
                    "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                    "property float y\nproperty float z\nproperty list uchar int idx\n"
                    "end_header\n");
              }),
              AllOf(HasSubstr("cloud.ply:3:"), HasSubstr("'idx' is a list")));
  EXPECT_THAT(
      InputErrorOf([] { Parse("ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\n"); }),
      AllOf(HasSubstr("cloud.ply:4:"), HasSubstr("unknown property type 'float128'")));
  EXPECT_THAT(InputErrorOf([] {
                Parse(
                    "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                    "property float y\nproperty float z\nproperty float red\n"
                    "property float green\nproperty float blue\nend_header\n");
              }),
              HasSubstr("'red' must be uchar"));
  EXPECT_THAT(InputErrorOf([] { Parse("ply\nformat ascii 1.0\nelement vertex 1\n"); }),
              HasSubstr("no end_header"));
  EXPECT_THAT(InputErrorOf([] { Parse("ply\nformat ascii 1.0\nelement face 1\nend_header\n"); }),
              HasSubstr("no vertex element"));
}

TEST(Ply, BodyErrors) {
  const std::string header =
      "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
      "property float z\nend_header\n";
  EXPECT_THAT(InputErrorOf([&] { Parse(header + "1 2 3\n1 nan 3\n"); }),
              AllOf(HasSubstr("cloud.ply:9:"), HasSubstr("expected y"), HasSubstr("'nan'")));
  EXPECT_THAT(InputErrorOf([&] { Parse(header + "1 2 3\n1 2\n"); }),
              AllOf(HasSubstr("cloud.ply:9:"), HasSubstr("expected 3 values")));
  EXPECT_THAT(InputErrorOf([&] { Parse(header + "1 2 3 4 5 6\n"); }),
              AllOf(HasSubstr("cloud.ply:8:"), HasSubstr("expected 3 values")));

  // Binary: truncated body, and a count far beyond the file, refused before allocating.
  const std::string binary = BinaryFull(false);
  const std::size_t body = binary.find("end_header\n") + 11;
  EXPECT_THAT(InputErrorOf([&] { Parse(binary.substr(0, body + 40)); }),
              AllOf(HasSubstr("cloud.ply: byte offset " + std::to_string(body)),
                    HasSubstr("declares 2 vertices of 31 bytes"), HasSubstr("truncated")));
  std::string huge = binary;
  huge.replace(huge.find("vertex 2"), 8, "vertex 1000000000000");
  EXPECT_THAT(InputErrorOf([&] { Parse(huge); }), HasSubstr("declares 1000000000000 vertices"));
  std::string huge_ascii = AsciiFull();
  huge_ascii.replace(huge_ascii.find("vertex 2"), 8, "vertex 1000000000000");
  EXPECT_THAT(InputErrorOf([&] { Parse(huge_ascii); }),
              AllOf(HasSubstr("cloud.ply:4:"), HasSubstr("1000000000000 vertices")));

  std::string nan = BinaryFull(false);
  const float bad = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(nan.data() + body + 31 + 4, &bad, sizeof(bad));  // y of the second vertex
  EXPECT_THAT(InputErrorOf([&] { Parse(nan); }),
              AllOf(HasSubstr("byte offset " + std::to_string(body + 31)), HasSubstr("vertex 1"),
                    HasSubstr("not finite")));

  EXPECT_THAT(InputErrorOf([] { ReadPly("/nonexistent/cloud.ply"); }),
              HasSubstr("/nonexistent/cloud.ply: cannot open"));
}

TEST(Ply, WriteThenRead) {
  PointCloud cloud;
  cloud.positions = {{1.0 / 3, -2e-9, 1e12}, {0, 0, 0}, {-5.5, 6.25, 7}};
  const ScratchDir scratch;
  WritePly(cloud, scratch / "positions.ply");
  PointCloud back = ReadPly(scratch / "positions.ply");
  EXPECT_EQ(back.positions, cloud.positions);
  EXPECT_TRUE(back.normals.empty());
  EXPECT_TRUE(back.colors.empty());

  cloud.normals = {{0, 0, 1}, {0.6, 0.8, 0}, {-1, 0, 0}};
  cloud.colors = {Rgb(1, 2, 3), Rgb(250, 0, 9), Rgb(7, 7, 7)};
  WritePly(cloud, scratch / "full.ply");
  back = ReadPly(scratch / "full.ply");
  EXPECT_EQ(back.positions, cloud.positions);
  EXPECT_EQ(back.normals, cloud.normals);
  EXPECT_EQ(back.colors, cloud.colors);

  cloud.colors.pop_back();
  EXPECT_THROW(WritePly(cloud, scratch / "bad.ply"), InputError);
}

TEST(Ply, ReplacePointsWithCloud) {
  Reconstruction rec;
  Image image;
  image.id = 1;
  image.points2d.push_back({Eigen::Vector2d(1, 2), 5});
  rec.images.emplace(1, image);
  rec.points.push_back({});
  rec.points.back().id = 5;
  rec.points.back().track.push_back({1, 0});

  PointCloud cloud = Parse(AsciiFull());
  cloud.normals[1] = {0, 3, 4};
  ReplacePointsWithCloud(cloud, &rec);
  ASSERT_EQ(rec.points.size(), 2u);
  EXPECT_EQ(rec.points[1].xyz, Eigen::Vector3d(-1.5, 0.25, 7));
  EXPECT_EQ(rec.points[1].rgb, Rgb(1, 2, 3));
  EXPECT_TRUE(rec.points[0].track.empty());
  EXPECT_EQ(rec.images.at(1).points2d[0].point3d_id, -1);
  EXPECT_EQ(rec.normal_source, NormalSource::kInput);
  ASSERT_EQ(rec.normals.size(), 2u);
  EXPECT_NEAR((rec.normals[1] - Eigen::Vector3d(0, 0.6, 0.8)).norm(), 0, 1e-15);

  cloud.normals.clear();
  ReplacePointsWithCloud(cloud, &rec);
  EXPECT_EQ(rec.normal_source, NormalSource::kNone);
  EXPECT_TRUE(rec.normals.empty());

  cloud.normals = {{0, 0, 0}, {0, 0, 1}};
  EXPECT_THROW(ReplacePointsWithCloud(cloud, &rec), InputError);
}

}  // namespace
}  // namespace sextant
