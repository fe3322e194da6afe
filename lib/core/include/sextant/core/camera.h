// Pinhole cameras with the distortion models of COLMAP that Sextant reads.
//
// Intrinsics are held in Sextant's pixel convention (pixel (0,0) is the centre of the top-left
// pixel, see pixel_convention.h); FromColmap/ToColmapParams convert. Every model is stored in
// the general OpenCV form (fx, fy, cx, cy, k1, k2, p1, p2); the model says which are free.
#pragma once

#include <Eigen/Core>

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace sextant {

enum class CameraModel { kSimplePinhole, kPinhole, kSimpleRadial, kRadial, kOpenCV };

// COLMAP's name for the model ("PINHOLE", ...), and back; nullopt for an unknown name.
std::string_view CameraModelName(CameraModel model);
std::optional<CameraModel> CameraModelFromName(std::string_view name);
// COLMAP's model id (cameras.bin) and back.
int CameraModelColmapId(CameraModel model);
std::optional<CameraModel> CameraModelFromColmapId(int id);
// Number of parameters COLMAP stores for the model.
int CameraModelNumParams(CameraModel model);

struct Camera {
  CameraModel model = CameraModel::kPinhole;
  int width = 0;
  int height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;  // pixels, Sextant convention
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0;  // OpenCV's radial and tangential coefficients

  // From COLMAP's parameter list (its pixel convention); throws InputError on a wrong count or
  // a value that is not finite.
  static Camera FromColmap(CameraModel model, int width, int height,
                           const std::vector<double>& colmap_params);
  std::vector<double> ToColmapParams() const;

  bool HasDistortion() const { return k1 != 0 || k2 != 0 || p1 != 0 || p2 != 0; }
  // Distorts normalized coordinates (x/z, y/z).
  Eigen::Vector2d Distort(const Eigen::Vector2d& normalized) const;
  // Inverts Distort by Newton's method; exact for undistorted models.
  Eigen::Vector2d Undistort(const Eigen::Vector2d& distorted) const;
  // Projects a point in camera coordinates (z > 0 expected) to pixels, distortion applied.
  Eigen::Vector2d ImageFromCam(const Eigen::Vector3d& point_in_cam) const;
  // Normalized, undistorted coordinates of a pixel.
  Eigen::Vector2d NormalizedFromImage(const Eigen::Vector2d& pixel) const;
  Eigen::Matrix3d K() const;

  // Empty when valid, otherwise what is wrong ("fx must be positive and finite").
  std::string Validate() const;
};

}  // namespace sextant
