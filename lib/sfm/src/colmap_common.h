// Private pieces shared by the COLMAP text and binary readers.
#pragma once

#include <Eigen/Geometry>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>

#include "sextant/core/camera.h"
#include "sextant/internal/text_parse.h"

namespace sextant::internal {

// COLMAP's "no 3D point" id in binary files.
inline constexpr std::uint64_t kColmapInvalidPoint3D = std::numeric_limits<std::uint64_t>::max();
// Largest point id Sextant can hold (Point2D::point3d_id is signed).
inline constexpr std::uint64_t kMaxPoint3DId =
    static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max());

// Creates the model folder of a writer; IoError when that fails.
void CreateModelDir(const std::filesystem::path& dir);

}  // namespace sextant::internal
