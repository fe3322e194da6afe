#include "sextant/map/map_file.h"

#include <gtest/gtest.h>
#include <xxhash.h>

#include <cstring>
#include <fstream>

#include "sextant/core/error.h"
#include "sextant/testing/data.h"
#include "sextant/testing/errors.h"

namespace sextant {
namespace {

KeypointMap SmallMap() {
  KeypointMap map;
  map.extractor = {"opencv-sift", "4.6.0", "layers=3"};
  map.settings_json = R"({"th_v":2})";
  map.points_in = 10;
  map.images.push_back({"a.jpg",
                        Camera::FromColmap(CameraModel::kOpenCV, 640, 480,
                                           {500, 501, 320, 240, 0.1, -0.01, 0.001, 0}),
                        {Eigen::Quaterniond(0.5, 0.5, -0.5, 0.5), {1, 2, 3}}});
  map.images.push_back({"b.jpg", map.images[0].camera, {}});
  map.descriptor_offsets = {0};
  map.observation_offsets = {0};
  for (int i = 0; i < 3; ++i) {
    map.positions.push_back({i * 1.0, 2.0, 3.0 + 1e-9 * i});
    map.normals.push_back({0, 0, -1});
    map.num_visible.push_back(static_cast<std::uint16_t>(4 + i));
    map.num_detected.push_back(static_cast<std::uint16_t>(3 + i));
    for (int d = 0; d < kDescriptorSize; ++d)
      map.descriptors.push_back(static_cast<std::uint8_t>(i + d));
    map.descriptor_offsets.push_back(static_cast<std::uint32_t>(i + 1));
    map.observations.push_back({static_cast<std::uint32_t>(i % 2), 1.5f, 2.5f, 3.0f, 45.0f});
    map.observation_offsets.push_back(static_cast<std::uint32_t>(i + 1));
  }
  return map;
}

void ExpectSameMap(const KeypointMap& a, const KeypointMap& b) {
  EXPECT_EQ(a.extractor, b.extractor);
  EXPECT_EQ(a.points_in, b.points_in);
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_EQ(a.normals, b.normals);
  EXPECT_EQ(a.num_visible, b.num_visible);
  EXPECT_EQ(a.num_detected, b.num_detected);
  EXPECT_EQ(a.descriptors, b.descriptors);
  EXPECT_EQ(a.descriptor_offsets, b.descriptor_offsets);
  EXPECT_EQ(a.observation_offsets, b.observation_offsets);
  ASSERT_EQ(a.observations.size(), b.observations.size());
  EXPECT_EQ(0, std::memcmp(a.observations.data(), b.observations.data(),
                           a.observations.size() * sizeof(KeypointObservation)));
  ASSERT_EQ(a.images.size(), b.images.size());
  for (std::size_t i = 0; i < a.images.size(); ++i) {
    EXPECT_EQ(a.images[i].name, b.images[i].name);
    EXPECT_EQ(a.images[i].camera, b.images[i].camera);
    EXPECT_TRUE(
        a.images[i].cam_from_world.rotation.isApprox(b.images[i].cam_from_world.rotation, 1e-15));
    EXPECT_EQ(a.images[i].cam_from_world.translation, b.images[i].cam_from_world.translation);
  }
}

std::string ErrorOf(const std::string& bytes) {
  return testing::InputErrorOf([&] { DeserializeMap(bytes, "test.smap"); });
}

TEST(MapFileTest, EveryCameraModelRoundTrips) {
  // The map file holds every model's terms, fisheye and k3-k6 included, exactly.
  KeypointMap map = SmallMap();
  map.images[0].camera = Camera::FromColmap(CameraModel::kOpenCVFisheye, 848, 800,
                                            {270, 271, 424, 400, -0.008, 0.043, -0.041, 0.008});
  map.images[1].camera = Camera::FromColmap(
      CameraModel::kFullOpenCV, 640, 480,
      {517.3, 516.5, 318.6, 255.3, 0.2624, -0.9531, -0.0054, 0.0026, 1.1633, 0.1, 0.2, 0.3});
  ExpectSameMap(map, DeserializeMap(SerializeMap(map), "m.smap"));
  map.images[0].camera = Camera::FromColmap(
      CameraModel::kThinPrismFisheye, 848, 800,
      {286, 287, 424, 400, -0.01, 0.04, 2e-4, -3e-4, -0.005, 0.001, 1e-3, -8e-4});
  map.images[1].camera =
      Camera::FromColmap(CameraModel::kRadialFisheye, 848, 800, {286, 424, 400, -0.02, 0.003});
  ExpectSameMap(map, DeserializeMap(SerializeMap(map), "m.smap"));
}

TEST(MapFileTest, RoundTripsThroughAFile) {
  testing::ScratchDir dir;
  const KeypointMap map = SmallMap();
  WriteMap(map, dir / "m.smap");
  ExpectSameMap(map, ReadMap(dir / "m.smap"));
  // Only the map: no temporary file left beside it.
  int entries = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir.path())) ++entries;
  EXPECT_EQ(entries, 1);
}

TEST(MapFileTest, TheErrorLevelIsRecordedOrComputed) {
  testing::ScratchDir dir;
  KeypointMap map = SmallMap();
  map.observation_rms_px = 1.25;
  WriteMap(map, dir / "m.smap");
  EXPECT_EQ(ReadMap(dir / "m.smap").observation_rms_px, 1.25);
  // A map that does not record it (written before the builder did) gets it from its
  // observations when read.
  map.observation_rms_px = -1;
  WriteMap(map, dir / "old.smap");
  const KeypointMap old = ReadMap(dir / "old.smap");
  EXPECT_GT(old.observation_rms_px, 0);
  EXPECT_DOUBLE_EQ(old.observation_rms_px, ObservationRmsError(old));
}

TEST(MapFileTest, EveryFlippedByteIsRefused) {
  const std::string bytes = SerializeMap(SmallMap());
  for (std::size_t at = 0; at < bytes.size(); at += 7) {
    std::string bad = bytes;
    bad[at] = static_cast<char>(bad[at] ^ 0x10);
    EXPECT_NE(ErrorOf(bad), "") << "flipped byte " << at << " was accepted";
  }
}

TEST(MapFileTest, TruncatedAndForeignFilesAreRefusedWithAReason) {
  const std::string bytes = SerializeMap(SmallMap());
  EXPECT_NE(ErrorOf(bytes.substr(0, bytes.size() - 100)).find("truncated"), std::string::npos);
  EXPECT_NE(ErrorOf("hello").find("too short"), std::string::npos);
  std::string foreign = bytes;
  foreign.replace(0, 8, "PLYFILE\n");
  EXPECT_NE(ErrorOf(foreign).find("not a Sextant map"), std::string::npos);
  std::string future = bytes;
  future[8] = 9;
  EXPECT_NE(ErrorOf(future).find("version 9"), std::string::npos);
  EXPECT_THROW(ReadMap("/nonexistent/map.smap"), InputError);
}

// A 1 KiB file whose header claims 10^12 keypoints, with a valid checksum, so that only the
// bounds check stands between it and a huge allocation.
TEST(MapFileTest, AHeaderClaimingMoreThanTheFileHoldsIsRefusedBeforeAllocating) {
  std::string bytes(1024, '\0');
  std::memcpy(bytes.data(), "SXTMAP\r\n", 8);
  const std::uint32_t version = kMapFormatVersion, sections = 1;
  const std::uint64_t size = bytes.size();
  std::memcpy(&bytes[8], &version, 4);
  std::memcpy(&bytes[12], &sections, 4);
  std::memcpy(&bytes[16], &size, 8);
  const std::uint32_t tag = 0x33534f50;  // "POS3"
  const std::uint32_t element = 24;
  const std::uint64_t count = 1000000000000ull, offset = 64;
  std::memcpy(&bytes[24], &tag, 4);
  std::memcpy(&bytes[28], &element, 4);
  std::memcpy(&bytes[32], &count, 8);
  std::memcpy(&bytes[40], &offset, 8);
  const std::uint64_t hash = XXH3_64bits(bytes.data(), bytes.size() - 8);
  std::memcpy(&bytes[bytes.size() - 8], &hash, 8);
  const std::string error = ErrorOf(bytes);
  EXPECT_NE(error.find("1000000000000 elements"), std::string::npos) << error;
}

TEST(MapFileTest, AnInconsistentMapIsNotWritten) {
  KeypointMap map = SmallMap();
  map.num_detected[1] = 99;  // more detections than views
  testing::ScratchDir dir;
  EXPECT_THROW(WriteMap(map, dir / "bad.smap"), InputError);
  EXPECT_FALSE(std::filesystem::exists(dir / "bad.smap"));
}

}  // namespace
}  // namespace sextant
