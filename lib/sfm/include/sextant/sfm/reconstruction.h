// The in-memory Structure-from-Motion reconstruction that every reader fills: cameras, posed
// images, 3D points with their tracks, and optional normals.
//
// Conventions: cameras and 2D points in Sextant's pixel convention (core/pixel_convention.h);
// poses are cam_from_world; units are those of the input.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "sextant/core/camera.h"
#include "sextant/core/rigid3.h"

namespace sextant {

struct Point2D {
  Eigen::Vector2d xy = Eigen::Vector2d::Zero();
  std::int64_t point3d_id = -1;  // -1: not triangulated
};

struct Image {
  std::uint32_t id = 0;
  std::uint32_t camera_id = 0;
  std::string name;  // relative to the image folder, as in the model
  Rigid3 cam_from_world;
  std::vector<Point2D> points2d;
};

struct TrackElement {
  std::uint32_t image_id = 0;
  std::uint32_t point2d_idx = 0;
};

struct Point3D {
  std::uint64_t id = 0;
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero();
  Eigen::Matrix<std::uint8_t, 3, 1> rgb = Eigen::Matrix<std::uint8_t, 3, 1>::Zero();
  double error = -1;  // mean reprojection error in pixels, -1 when unknown
  std::vector<TrackElement> track;
};

// Where the normals of the points came from; recorded in the map.
enum class NormalSource {
  kNone,           // no normals: back-face culling is skipped
  kInput,          // given by the input (a dense PLY cloud)
  kPca,            // estimated by PCA over 3D neighbours, oriented toward the observing cameras
  kViewDirection,  // the mean direction from the point to the cameras that observe it
};
std::string_view NormalSourceName(NormalSource source);

struct Reconstruction {
  std::map<std::uint32_t, Camera> cameras;
  std::map<std::uint32_t, Image> images;
  std::vector<Point3D> points;
  // Empty, or one unit normal per point (same order as `points`).
  std::vector<Eigen::Vector3d> normals;
  NormalSource normal_source = NormalSource::kNone;
  std::string source;  // what was read, for messages and the map's record ("colmap-text DIR")

  const Image* FindImageByName(std::string_view name) const;
};

}  // namespace sextant
