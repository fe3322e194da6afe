#include "sextant/core/camera.h"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <Eigen/LU>

#include <array>
#include <cmath>

#include "sextant/core/error.h"
#include "sextant/core/pixel_convention.h"

namespace sextant {
namespace {

struct ModelInfo {
  CameraModel model;
  std::string_view name;
  int colmap_id;
  int num_params;
};

constexpr std::array<ModelInfo, 5> kModels = {{
    {CameraModel::kSimplePinhole, "SIMPLE_PINHOLE", 0, 3},
    {CameraModel::kPinhole, "PINHOLE", 1, 4},
    {CameraModel::kSimpleRadial, "SIMPLE_RADIAL", 2, 4},
    {CameraModel::kRadial, "RADIAL", 3, 5},
    {CameraModel::kOpenCV, "OPENCV", 4, 8},
}};

const ModelInfo& Info(CameraModel model) {
  for (const ModelInfo& info : kModels) {
    if (info.model == model) return info;
  }
  return kModels[1];
}

}  // namespace

std::string_view CameraModelName(CameraModel model) { return Info(model).name; }

std::optional<CameraModel> CameraModelFromName(std::string_view name) {
  for (const ModelInfo& info : kModels) {
    if (info.name == name) return info.model;
  }
  return std::nullopt;
}

int CameraModelColmapId(CameraModel model) { return Info(model).colmap_id; }

std::optional<CameraModel> CameraModelFromColmapId(int id) {
  for (const ModelInfo& info : kModels) {
    if (info.colmap_id == id) return info.model;
  }
  return std::nullopt;
}

int CameraModelNumParams(CameraModel model) { return Info(model).num_params; }

Camera Camera::FromColmap(CameraModel model, int width, int height, const std::vector<double>& p) {
  const int expected = CameraModelNumParams(model);
  if (static_cast<int>(p.size()) != expected) {
    throw InputError(fmt::format("camera model {} takes {} parameters, got {}",
                                 CameraModelName(model), expected, p.size()));
  }
  for (double v : p) {
    if (!std::isfinite(v)) {
      throw InputError(fmt::format("camera parameter is not finite ({})", v));
    }
  }
  Camera c;
  c.model = model;
  c.width = width;
  c.height = height;
  switch (model) {
    case CameraModel::kSimplePinhole:
      c.fx = c.fy = p[0], c.cx = p[1], c.cy = p[2];
      break;
    case CameraModel::kPinhole:
      c.fx = p[0], c.fy = p[1], c.cx = p[2], c.cy = p[3];
      break;
    case CameraModel::kSimpleRadial:
      c.fx = c.fy = p[0], c.cx = p[1], c.cy = p[2], c.k1 = p[3];
      break;
    case CameraModel::kRadial:
      c.fx = c.fy = p[0], c.cx = p[1], c.cy = p[2], c.k1 = p[3], c.k2 = p[4];
      break;
    case CameraModel::kOpenCV:
      c.fx = p[0], c.fy = p[1], c.cx = p[2], c.cy = p[3];
      c.k1 = p[4], c.k2 = p[5], c.p1 = p[6], c.p2 = p[7];
      break;
  }
  c.cx = PixelFromColmap(c.cx);
  c.cy = PixelFromColmap(c.cy);
  if (std::string problem = c.Validate(); !problem.empty()) throw InputError(problem);
  return c;
}

std::vector<double> Camera::ToColmapParams() const {
  const double ccx = ColmapFromPixel(cx), ccy = ColmapFromPixel(cy);
  switch (model) {
    case CameraModel::kSimplePinhole:
      return {fx, ccx, ccy};
    case CameraModel::kPinhole:
      return {fx, fy, ccx, ccy};
    case CameraModel::kSimpleRadial:
      return {fx, ccx, ccy, k1};
    case CameraModel::kRadial:
      return {fx, ccx, ccy, k1, k2};
    case CameraModel::kOpenCV:
      return {fx, fy, ccx, ccy, k1, k2, p1, p2};
  }
  return {};
}

Eigen::Vector2d Camera::Distort(const Eigen::Vector2d& n) const {
  const double x = n.x(), y = n.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + k1 * r2 + k2 * r2 * r2;
  return {x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
          y * radial + 2 * p2 * x * y + p1 * (r2 + 2 * y * y)};
}

Eigen::Vector2d Camera::Undistort(const Eigen::Vector2d& d) const {
  if (!HasDistortion()) return d;
  Eigen::Vector2d n = d;
  for (int iteration = 0; iteration < 50; ++iteration) {
    const double x = n.x(), y = n.y();
    const double r2 = x * x + y * y;
    const double radial = 1.0 + k1 * r2 + k2 * r2 * r2;
    const double dradial = 2 * k1 + 4 * k2 * r2;  // d(radial)/d(r2)
    Eigen::Matrix2d jacobian;
    jacobian(0, 0) = radial + x * dradial * 2 * x + 2 * p1 * y + 6 * p2 * x;
    jacobian(0, 1) = x * dradial * 2 * y + 2 * p1 * x + 2 * p2 * y;
    jacobian(1, 0) = y * dradial * 2 * x + 2 * p2 * y + 2 * p1 * x;
    jacobian(1, 1) = radial + y * dradial * 2 * y + 2 * p2 * x + 6 * p1 * y;
    const Eigen::Vector2d step = jacobian.inverse() * (Distort(n) - d);
    n -= step;
    if (step.squaredNorm() < 1e-24) break;
  }
  return n;
}

Eigen::Vector2d Camera::ImageFromCam(const Eigen::Vector3d& p) const {
  const Eigen::Vector2d d = Distort(p.hnormalized());
  return {fx * d.x() + cx, fy * d.y() + cy};
}

Eigen::Vector2d Camera::NormalizedFromImage(const Eigen::Vector2d& pixel) const {
  return Undistort({(pixel.x() - cx) / fx, (pixel.y() - cy) / fy});
}

Eigen::Matrix3d Camera::K() const {
  Eigen::Matrix3d k;
  k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return k;
}

std::string Camera::Validate() const {
  if (width <= 0 || height <= 0) {
    return fmt::format("image size must be positive, got {}x{}", width, height);
  }
  if (!(std::isfinite(fx) && fx > 0) || !(std::isfinite(fy) && fy > 0)) {
    return fmt::format("focal lengths must be positive and finite, got fx {} fy {}", fx, fy);
  }
  for (double v : {cx, cy, k1, k2, p1, p2}) {
    if (!std::isfinite(v)) return "camera parameters must be finite";
  }
  return {};
}

}  // namespace sextant
