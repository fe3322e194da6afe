#include "sextant/core/camera.h"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <Eigen/LU>

#include <array>
#include <cmath>
#include <limits>
#include <numbers>

#include "sextant/core/error.h"
#include "sextant/core/pixel_convention.h"

namespace sextant {
namespace {

// A parameter of a COLMAP model: which field it is ("f" sets both focal lengths).
enum class Param { kF, kFx, kFy, kCx, kCy, kK1, kK2, kK3, kK4, kK5, kK6, kP1, kP2, kSx1, kSy1 };

struct ModelInfo {
  CameraModel model;
  std::string_view name;
  int colmap_id;
  bool fisheye;
  std::string_view param_names;
  std::array<Param, 12> params;
  int num_params;
};

using P = Param;
constexpr std::array<ModelInfo, 10> kModels = {{
    {CameraModel::kSimplePinhole,
     "SIMPLE_PINHOLE",
     0,
     false,
     "f, cx, cy",
     {P::kF, P::kCx, P::kCy},
     3},
    {CameraModel::kPinhole,
     "PINHOLE",
     1,
     false,
     "fx, fy, cx, cy",
     {P::kFx, P::kFy, P::kCx, P::kCy},
     4},
    {CameraModel::kSimpleRadial,
     "SIMPLE_RADIAL",
     2,
     false,
     "f, cx, cy, k",
     {P::kF, P::kCx, P::kCy, P::kK1},
     4},
    {CameraModel::kRadial,
     "RADIAL",
     3,
     false,
     "f, cx, cy, k1, k2",
     {P::kF, P::kCx, P::kCy, P::kK1, P::kK2},
     5},
    {CameraModel::kOpenCV,
     "OPENCV",
     4,
     false,
     "fx, fy, cx, cy, k1, k2, p1, p2",
     {P::kFx, P::kFy, P::kCx, P::kCy, P::kK1, P::kK2, P::kP1, P::kP2},
     8},
    {CameraModel::kOpenCVFisheye,
     "OPENCV_FISHEYE",
     5,
     true,
     "fx, fy, cx, cy, k1, k2, k3, k4",
     {P::kFx, P::kFy, P::kCx, P::kCy, P::kK1, P::kK2, P::kK3, P::kK4},
     8},
    {CameraModel::kFullOpenCV,
     "FULL_OPENCV",
     6,
     false,
     "fx, fy, cx, cy, k1, k2, p1, p2, k3, k4, k5, k6",
     {P::kFx, P::kFy, P::kCx, P::kCy, P::kK1, P::kK2, P::kP1, P::kP2, P::kK3, P::kK4, P::kK5,
      P::kK6},
     12},
    {CameraModel::kSimpleRadialFisheye,
     "SIMPLE_RADIAL_FISHEYE",
     8,
     true,
     "f, cx, cy, k",
     {P::kF, P::kCx, P::kCy, P::kK1},
     4},
    {CameraModel::kRadialFisheye,
     "RADIAL_FISHEYE",
     9,
     true,
     "f, cx, cy, k1, k2",
     {P::kF, P::kCx, P::kCy, P::kK1, P::kK2},
     5},
    {CameraModel::kThinPrismFisheye,
     "THIN_PRISM_FISHEYE",
     10,
     true,
     "fx, fy, cx, cy, k1, k2, p1, p2, k3, k4, sx1, sy1",
     {P::kFx, P::kFy, P::kCx, P::kCy, P::kK1, P::kK2, P::kP1, P::kP2, P::kK3, P::kK4, P::kSx1,
      P::kSy1},
     12},
}};

const ModelInfo& Info(CameraModel model) {
  for (const ModelInfo& info : kModels) {
    if (info.model == model) return info;
  }
  return kModels[1];
}

double* Field(Camera* c, Param p) {
  switch (p) {
    case P::kF:
    case P::kFx:
      return &c->fx;
    case P::kFy:
      return &c->fy;
    case P::kCx:
      return &c->cx;
    case P::kCy:
      return &c->cy;
    case P::kK1:
      return &c->k1;
    case P::kK2:
      return &c->k2;
    case P::kK3:
      return &c->k3;
    case P::kK4:
      return &c->k4;
    case P::kK5:
      return &c->k5;
    case P::kK6:
      return &c->k6;
    case P::kP1:
      return &c->p1;
    case P::kP2:
      return &c->p2;
    case P::kSx1:
      return &c->sx1;
    case P::kSy1:
      return &c->sy1;
  }
  return &c->fx;
}

bool HasParam(const ModelInfo& info, Param p) {
  for (int i = 0; i < info.num_params; ++i) {
    if (info.params[static_cast<std::size_t>(i)] == p) return true;
  }
  return false;
}

// The radial factor g(r^2) and its derivative dg/d(r^2).
struct Radial {
  double g;
  double dg;
};

Radial RadialFactor(const Camera& c, double r2) {
  if (c.IsFisheye()) {
    const double g = 1 + r2 * (c.k1 + r2 * (c.k2 + r2 * (c.k3 + r2 * c.k4)));
    const double dg = c.k1 + r2 * (2 * c.k2 + r2 * (3 * c.k3 + r2 * 4 * c.k4));
    return {g, dg};
  }
  const double n = 1 + r2 * (c.k1 + r2 * (c.k2 + r2 * c.k3));
  const double d = 1 + r2 * (c.k4 + r2 * (c.k5 + r2 * c.k6));
  const double dn = c.k1 + r2 * (2 * c.k2 + r2 * 3 * c.k3);
  const double dd = c.k4 + r2 * (2 * c.k5 + r2 * 3 * c.k6);
  return {n / d, (dn * d - n * dd) / (d * d)};
}

bool HasTangential(const Camera& c) { return c.p1 != 0 || c.p2 != 0 || c.sx1 != 0 || c.sy1 != 0; }

// Solves r g(r^2) = distorted_radius for r in [0, upper] (the radial map is increasing there)
// by Newton's method, falling back to bisection when a step leaves the bracket.
double UndistortRadius(const Camera& c, double distorted_radius, double upper) {
  double lo = 0, hi = upper, r = std::min(distorted_radius, upper);
  for (int iteration = 0; iteration < 100; ++iteration) {
    const Radial radial = RadialFactor(c, r * r);
    const double f = r * radial.g - distorted_radius;
    if (f > 0) {
      hi = r;
    } else {
      lo = r;
    }
    const double df = radial.g + 2 * r * r * radial.dg;
    double next = df > 0 ? r - f / df : 0.5 * (lo + hi);
    if (!(next > lo && next < hi)) next = std::isfinite(hi) ? 0.5 * (lo + hi) : 2 * r + 1e-3;
    if (std::abs(next - r) <= 1e-15 * (1 + r)) return next;
    r = next;
  }
  return r;
}

Eigen::Vector2d UndistortWithin(const Camera& c, const Eigen::Vector2d& d, double upper) {
  const double rd = d.norm();
  if (rd == 0) return d;
  Eigen::Vector2d n = d * (UndistortRadius(c, rd, upper) / rd);
  if (!HasTangential(c)) return n;
  for (int iteration = 0; iteration < 30; ++iteration) {
    const Eigen::Vector2d step = c.DistortJacobian(n).inverse() * (c.Distort(n) - d);
    if (!step.allFinite()) break;
    n -= step;
    if (step.squaredNorm() < 1e-30 * (1 + n.squaredNorm())) break;
  }
  return n;
}

// d plane / d point.
Eigen::Matrix<double, 2, 3> PlaneJacobian(const Camera& c, const Eigen::Vector3d& p) {
  const double x = p.x(), y = p.y(), z = p.z();
  const double rho2 = x * x + y * y;
  Eigen::Matrix<double, 2, 3> j;
  if (!c.IsFisheye() || (rho2 < 1e-16 * z * z && z > 0)) {
    // Perspective, or a fisheye ray on its axis, where both mappings agree to first order.
    const double iz = 1 / z;
    j << iz, 0, -x * iz * iz, 0, iz, -y * iz * iz;
    return j;
  }
  const double rho = std::sqrt(rho2);
  const double n2 = rho2 + z * z;
  const double theta = std::atan2(rho, z);
  const double s = theta / rho;
  const Eigen::Vector3d dtheta(z * x / (rho * n2), z * y / (rho * n2), -rho / n2);
  const Eigen::Vector3d drho(x / rho, y / rho, 0);
  const Eigen::Vector3d ds = (dtheta - s * drho) / rho;
  j.row(0) = x * ds.transpose();
  j.row(1) = y * ds.transpose();
  j(0, 0) += s;
  j(1, 1) += s;
  return j;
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

std::string CameraModelList() {
  std::string list;
  for (const ModelInfo& info : kModels) {
    list += fmt::format("{}{} (id {})", list.empty() ? "" : ", ", info.name, info.colmap_id);
  }
  return list;
}

std::string_view ColmapModelNameOfId(int id) {
  if (const auto model = CameraModelFromColmapId(id)) return CameraModelName(*model);
  if (id == 7) return "FOV";
  if (id == 11) return "RAD_TAN_THIN_PRISM_FISHEYE";
  return {};
}

std::string UnsupportedCameraModelText(std::string_view name) {
  for (int id = 0; id < 16; ++id) {
    if (ColmapModelNameOfId(id) == name) {
      return fmt::format(
          "camera model {} is not one Sextant reads ({}); re-run COLMAP with one of those, or "
          "undistort the images first (colmap image_undistorter)",
          name, CameraModelList());
    }
  }
  return fmt::format("unknown camera model '{}'; expected one of {}", name, CameraModelList());
}

int CameraModelNumParams(CameraModel model) { return Info(model).num_params; }
std::string_view CameraModelParamNames(CameraModel model) { return Info(model).param_names; }
bool IsFisheyeModel(CameraModel model) { return Info(model).fisheye; }

Camera Camera::FromParams(CameraModel model, int width, int height, const std::vector<double>& p) {
  const ModelInfo& info = Info(model);
  if (static_cast<int>(p.size()) != info.num_params) {
    throw InputError(fmt::format("camera model {} takes {} parameters ({}), got {}", info.name,
                                 info.num_params, info.param_names, p.size()));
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
  for (int i = 0; i < info.num_params; ++i) {
    const Param param = info.params[static_cast<std::size_t>(i)];
    *Field(&c, param) = p[static_cast<std::size_t>(i)];
    if (param == P::kF) c.fy = c.fx;
  }
  const std::string problem = width == 0 && height == 0 ? c.ValidateIntrinsics() : c.Validate();
  if (!problem.empty()) throw InputError(problem);
  return c;
}

Camera Camera::FromColmap(CameraModel model, int width, int height, const std::vector<double>& p) {
  std::vector<double> params = p;
  const ModelInfo& info = Info(model);
  for (int i = 0; i < info.num_params && i < static_cast<int>(params.size()); ++i) {
    const Param param = info.params[static_cast<std::size_t>(i)];
    if (param == P::kCx || param == P::kCy) {
      params[static_cast<std::size_t>(i)] = PixelFromColmap(params[static_cast<std::size_t>(i)]);
    }
  }
  return FromParams(model, width, height, params);
}

std::vector<double> Camera::ToParams() const {
  const ModelInfo& info = Info(model);
  Camera copy = *this;
  std::vector<double> params;
  for (int i = 0; i < info.num_params; ++i) {
    params.push_back(*Field(&copy, info.params[static_cast<std::size_t>(i)]));
  }
  return params;
}

std::vector<double> Camera::ToColmapParams() const {
  std::vector<double> params = ToParams();
  const ModelInfo& info = Info(model);
  for (int i = 0; i < info.num_params; ++i) {
    const Param param = info.params[static_cast<std::size_t>(i)];
    if (param == P::kCx || param == P::kCy) {
      params[static_cast<std::size_t>(i)] = ColmapFromPixel(params[static_cast<std::size_t>(i)]);
    }
  }
  return params;
}

bool Camera::HasDistortion() const {
  for (double v : {k1, k2, k3, k4, k5, k6, p1, p2, sx1, sy1}) {
    if (v != 0) return true;
  }
  return false;
}

Eigen::Vector2d Camera::PlaneFromCam(const Eigen::Vector3d& p) const {
  if (!IsFisheye()) return p.hnormalized();
  const double rho = p.head<2>().norm();
  if (rho == 0) return {p.z() >= 0 ? 0.0 : std::numbers::pi, 0.0};
  return p.head<2>() * (std::atan2(rho, p.z()) / rho);
}

Eigen::Vector3d Camera::CamFromPlane(const Eigen::Vector2d& plane) const {
  if (!IsFisheye()) return plane.homogeneous().normalized();
  const double theta = plane.norm();
  if (theta < 1e-300) return Eigen::Vector3d::UnitZ();
  const Eigen::Vector2d direction = plane / theta;
  return {std::sin(theta) * direction.x(), std::sin(theta) * direction.y(), std::cos(theta)};
}

Eigen::Vector2d Camera::Distort(const Eigen::Vector2d& n) const {
  const double x = n.x(), y = n.y();
  const double r2 = x * x + y * y;
  const double g = RadialFactor(*this, r2).g;
  return {x * g + 2 * p1 * x * y + p2 * (r2 + 2 * x * x) + sx1 * r2,
          y * g + 2 * p2 * x * y + p1 * (r2 + 2 * y * y) + sy1 * r2};
}

Eigen::Matrix2d Camera::DistortJacobian(const Eigen::Vector2d& n) const {
  const double x = n.x(), y = n.y();
  const Radial r = RadialFactor(*this, x * x + y * y);
  Eigen::Matrix2d j;
  j(0, 0) = r.g + 2 * x * x * r.dg + 2 * p1 * y + 6 * p2 * x + 2 * sx1 * x;
  j(0, 1) = 2 * x * y * r.dg + 2 * p1 * x + 2 * p2 * y + 2 * sx1 * y;
  j(1, 0) = 2 * x * y * r.dg + 2 * p2 * y + 2 * p1 * x + 2 * sy1 * x;
  j(1, 1) = r.g + 2 * y * y * r.dg + 2 * p2 * x + 6 * p1 * y + 2 * sy1 * y;
  return j;
}

Eigen::Vector2d Camera::Undistort(const Eigen::Vector2d& d) const {
  if (!HasDistortion()) return d;
  return UndistortWithin(*this, d, std::numeric_limits<double>::infinity());
}

Eigen::Vector2d Camera::ImageFromCam(const Eigen::Vector3d& p) const {
  const Eigen::Vector2d d = Distort(PlaneFromCam(p));
  return {fx * d.x() + cx, fy * d.y() + cy};
}

Eigen::Matrix<double, 2, 3> Camera::ImageFromCamJacobian(const Eigen::Vector3d& p) const {
  const Eigen::Matrix<double, 2, 3> plane = PlaneJacobian(*this, p);
  Eigen::Matrix<double, 2, 3> j = DistortJacobian(PlaneFromCam(p)) * plane;
  j.row(0) *= fx;
  j.row(1) *= fy;
  return j;
}

Eigen::Vector3d Camera::CamRayFromImage(const Eigen::Vector2d& pixel) const {
  return CamFromPlane(Undistort({(pixel.x() - cx) / fx, (pixel.y() - cy) / fy}));
}

Eigen::Vector2d Camera::NormalizedFromImage(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector2d plane = Undistort({(pixel.x() - cx) / fx, (pixel.y() - cy) / fy});
  return IsFisheye() ? CamFromPlane(plane).hnormalized() : plane;
}

CameraDomain Camera::Domain() const {
  // Scan the angle from the axis in steps of 0.05 degrees for the first place where the radial
  // map r g(r^2) stops increasing (or its denominator stops being positive), then bisect.
  const bool fisheye = IsFisheye();
  const double last_angle = fisheye ? std::numbers::pi : 89.95 * std::numbers::pi / 180;
  const auto radius_of = [&](double angle) { return fisheye ? angle : std::tan(angle); };
  const auto increasing = [&](double r) {
    const Radial radial = RadialFactor(*this, r * r);
    if (!fisheye && 1 + r * r * (k4 + r * r * (k5 + r * r * k6)) <= 0) return false;
    const double slope = radial.g + 2 * r * r * radial.dg;
    return std::isfinite(slope) && slope > 0 && radial.g > 0;
  };
  const int steps = fisheye ? 3600 : 1799;
  double good = 0;
  double bad = -1;
  for (int i = 1; i <= steps; ++i) {
    const double angle = last_angle * i / steps;
    if (!increasing(radius_of(angle))) {
      bad = angle;
      break;
    }
    good = angle;
  }
  if (bad > 0) {
    for (int i = 0; i < 60; ++i) {
      const double mid = 0.5 * (good + bad);
      (increasing(radius_of(mid)) ? good : bad) = mid;
    }
  }
  CameraDomain domain;
  domain.max_radius = radius_of(good);
  domain.max_distorted_radius =
      domain.max_radius * RadialFactor(*this, domain.max_radius * domain.max_radius).g;
  return domain;
}

bool Camera::Project(const Eigen::Vector3d& p, const CameraDomain& domain,
                     Eigen::Vector2d* pixel) const {
  if (!IsFisheye() && !(p.z() > 0)) return false;
  const Eigen::Vector2d plane = PlaneFromCam(p);
  if (!(plane.squaredNorm() <= domain.max_radius * domain.max_radius)) return false;
  const Eigen::Vector2d d = Distort(plane);
  *pixel = {fx * d.x() + cx, fy * d.y() + cy};
  return true;
}

bool Camera::Unproject(const Eigen::Vector2d& pixel, const CameraDomain& domain,
                       Eigen::Vector3d* ray) const {
  const Eigen::Vector2d d((pixel.x() - cx) / fx, (pixel.y() - cy) / fy);
  if (!(d.norm() <= domain.max_distorted_radius)) return false;
  *ray = CamFromPlane(HasDistortion() ? UndistortWithin(*this, d, domain.max_radius) : d);
  return ray->allFinite();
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
  return ValidateIntrinsics();
}

std::string Camera::ValidateIntrinsics() const {
  if (!(std::isfinite(fx) && fx > 0) || !(std::isfinite(fy) && fy > 0)) {
    return fmt::format("focal lengths must be positive and finite, got fx {} fy {}", fx, fy);
  }
  for (double v : {cx, cy, k1, k2, k3, k4, k5, k6, p1, p2, sx1, sy1}) {
    if (!std::isfinite(v)) return "camera parameters must be finite";
  }
  const ModelInfo& info = Info(model);
  if (HasParam(info, P::kF) && fx != fy) {
    return fmt::format("camera model {} has one focal length, got fx {} fy {}", info.name, fx, fy);
  }
  Camera copy = *this;
  for (auto [param, name] : {std::pair{P::kK1, "k1"},
                             {P::kK2, "k2"},
                             {P::kK3, "k3"},
                             {P::kK4, "k4"},
                             {P::kK5, "k5"},
                             {P::kK6, "k6"},
                             {P::kP1, "p1"},
                             {P::kP2, "p2"},
                             {P::kSx1, "sx1"},
                             {P::kSy1, "sy1"}}) {
    if (*Field(&copy, param) != 0 && !HasParam(info, param)) {
      return fmt::format("camera model {} has no {} (got {}); its parameters are {}", info.name,
                         name, *Field(&copy, param), info.param_names);
    }
  }
  return {};
}

}  // namespace sextant
