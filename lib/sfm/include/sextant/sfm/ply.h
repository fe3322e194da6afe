// PLY point clouds (ASCII and binary little-endian), as PMVS, OpenMVS and COLMAP's fusion write
// them: vertex x y z, optional nx ny nz, optional red green blue (uchar).
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <filesystem>
#include <istream>
#include <string>
#include <vector>

#include "sextant/sfm/reconstruction.h"

namespace sextant {

struct PointCloud {
  std::vector<Eigen::Vector3d> positions;
  std::vector<Eigen::Vector3d> normals;                   // empty when the file has none
  std::vector<Eigen::Matrix<std::uint8_t, 3, 1>> colors;  // empty when the file has none
};

PointCloud ReadPly(const std::filesystem::path& path);
PointCloud ReadPly(std::istream& in, const std::string& name);
// Writes binary little-endian PLY atomically (normals and colors when present).
void WritePly(const PointCloud& cloud, const std::filesystem::path& path);

// Replaces the reconstruction's points with the cloud's (empty tracks), as the paper used its
// PMVS cloud in place of the SfM points. Normals come along with NormalSource::kInput.
void ReplacePointsWithCloud(const PointCloud& cloud, Reconstruction* rec);

}  // namespace sextant
