#include "sextant/calibration/lens_fit.h"

#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <cfloat>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>

#include "sextant/core/error.h"
#include "sextant/core/intrinsics.h"

namespace sextant::calibration {
namespace {

// ChooseLens's thresholds (lens_fit.h states the rule).
constexpr double kMaxFocalRelativeStdDev = 0.01;
constexpr double kMaxPrincipalStdDevPx = 5;
// A difference of the criterion below 10 is not strong evidence (Kass and Raftery's scale).
constexpr double kEquivalentBic = 10;

struct ModelInfo {
  LensModel model;
  std::string_view name;
  CameraModel camera_model;
  std::vector<std::string> free;  // the free parameters, by IntrinsicsFields' names
};

const std::vector<ModelInfo>& Models() {
  static const std::vector<ModelInfo> models = {
      {LensModel::kPinhole4,
       "pinhole4",
       CameraModel::kOpenCV,
       {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"}},
      {LensModel::kFisheye,
       "fisheye",
       CameraModel::kOpenCVFisheye,
       {"fx", "fy", "cx", "cy", "k1", "k2", "k3", "k4"}},
      {LensModel::kPinhole5,
       "pinhole5",
       CameraModel::kFullOpenCV,
       {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"}},
      {LensModel::kRational,
       "rational",
       CameraModel::kFullOpenCV,
       {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"}},
  };
  return models;
}

const ModelInfo& Info(LensModel model) {
  for (const ModelInfo& info : Models()) {
    if (info.model == model) return info;
  }
  throw InputError("no lens model " + std::string(LensModelName(model)));
}

using Vector6d = Eigen::Matrix<double, 6, 1>;

// A view's board pose as OpenCV gives it: rotation vector then translation.
Vector6d PoseVector(const cv::Mat& rvec, const cv::Mat& tvec) {
  Vector6d v;
  for (int i = 0; i < 3; ++i) {
    v[i] = rvec.at<double>(i);
    v[3 + i] = tvec.at<double>(i);
  }
  return v;
}

struct ViewData {
  std::vector<Eigen::Vector3d> points;  // board frame
  std::vector<Eigen::Vector2d> pixels;
};

// Residuals (pixels, projected minus detected) of one view.
void Residuals(const Camera& camera, const ViewData& view, const Vector6d& pose,
               Eigen::VectorXd* out) {
  const Eigen::Vector3d w = pose.head<3>();
  const double angle = w.norm();
  const Eigen::Matrix3d rotation = angle > 0
                                       ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix()
                                       : Eigen::Matrix3d::Identity();
  out->resize(2 * static_cast<Eigen::Index>(view.points.size()));
  for (std::size_t i = 0; i < view.points.size(); ++i) {
    const Eigen::Vector2d p = camera.ImageFromCam(rotation * view.points[i] + pose.tail<3>());
    out->segment<2>(2 * static_cast<Eigen::Index>(i)) = p - view.pixels[i];
  }
}

Camera WithParameters(const ModelInfo& info, const Camera& base, const Eigen::VectorXd& values) {
  std::map<std::string, double> fields = IntrinsicsFields(base);
  for (std::size_t k = 0; k < info.free.size(); ++k) {
    fields[info.free[k]] = values[static_cast<Eigen::Index>(k)];
  }
  Camera c = CameraFromFields(info.camera_model, fields);
  c.width = base.width;
  c.height = base.height;
  return c;
}

// Standard deviations of the free intrinsics: Gauss-Newton covariance over intrinsics and view
// poses by central differences, the poses marginalised out (Schur complement), scaled by the
// residuals' variance.
std::map<std::string, double> StandardDeviations(const ModelInfo& info, const Camera& camera,
                                                 const std::vector<ViewData>& views,
                                                 const std::vector<Vector6d>& poses,
                                                 double sum_squared, std::size_t residuals) {
  const Eigen::Index k = static_cast<Eigen::Index>(info.free.size());
  Eigen::VectorXd x(k);
  {
    const std::map<std::string, double> fields = IntrinsicsFields(camera);
    for (Eigen::Index j = 0; j < k; ++j) x[j] = fields.at(info.free[static_cast<std::size_t>(j)]);
  }
  Eigen::MatrixXd reduced = Eigen::MatrixXd::Zero(k, k);  // the intrinsics' information
  Eigen::VectorXd plus, minus;
  for (std::size_t v = 0; v < views.size(); ++v) {
    const Eigen::Index n = 2 * static_cast<Eigen::Index>(views[v].points.size());
    Eigen::MatrixXd ji(n, k), jv(n, 6);
    for (Eigen::Index j = 0; j < k; ++j) {
      const double h = 1e-6 * (1 + std::abs(x[j]));
      Eigen::VectorXd xp = x, xm = x;
      xp[j] += h;
      xm[j] -= h;
      Residuals(WithParameters(info, camera, xp), views[v], poses[v], &plus);
      Residuals(WithParameters(info, camera, xm), views[v], poses[v], &minus);
      ji.col(j) = (plus - minus) / (2 * h);
    }
    for (int j = 0; j < 6; ++j) {
      const double h = 1e-7 * (1 + std::abs(poses[v][j]));
      Vector6d pp = poses[v], pm = poses[v];
      pp[j] += h;
      pm[j] -= h;
      Residuals(camera, views[v], pp, &plus);
      Residuals(camera, views[v], pm, &minus);
      jv.col(j) = (plus - minus) / (2 * h);
    }
    const Eigen::Matrix<double, 6, 6> hvv = jv.transpose() * jv;
    const Eigen::MatrixXd hiv = ji.transpose() * jv;
    reduced += ji.transpose() * ji - hiv * hvv.ldlt().solve(hiv.transpose());
  }
  const double dof = static_cast<double>(residuals) - static_cast<double>(k) -
                     6.0 * static_cast<double>(views.size());
  const double variance = sum_squared / std::max(1.0, dof);
  const Eigen::MatrixXd covariance =
      variance * reduced.ldlt().solve(Eigen::MatrixXd::Identity(k, k));
  std::map<std::string, double> deviations;
  for (Eigen::Index j = 0; j < k; ++j) {
    const double d = covariance(j, j);
    deviations[info.free[static_cast<std::size_t>(j)]] =
        d >= 0 ? std::sqrt(d) : std::numeric_limits<double>::infinity();
  }
  return deviations;
}

Camera CameraFromOpenCv(const ModelInfo& info, const cv::Mat& k, const cv::Mat& d, cv::Size size) {
  std::map<std::string, double> fields = {{"fx", k.at<double>(0, 0)},
                                          {"fy", k.at<double>(1, 1)},
                                          {"cx", k.at<double>(0, 2)},
                                          {"cy", k.at<double>(1, 2)}};
  const auto coefficient = [&](int i) {
    return i < static_cast<int>(d.total()) ? d.at<double>(i) : 0.0;
  };
  if (info.model == LensModel::kFisheye) {
    for (int i = 0; i < 4; ++i) fields[fmt::format("k{}", i + 1)] = coefficient(i);
  } else {
    // OpenCV's order: k1 k2 p1 p2 k3 k4 k5 k6.
    const char* names[] = {"k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"};
    for (int i = 0; i < 8; ++i) {
      if (std::find(info.free.begin(), info.free.end(), names[i]) != info.free.end()) {
        fields[names[i]] = coefficient(i);
      }
    }
  }
  Camera c = CameraFromFields(info.camera_model, fields);
  c.width = size.width;
  c.height = size.height;
  return c;
}

// A seed's radial map r -> r_d as this perspective model's coefficients, by linear least
// squares on r_d (1 + k4 r^2 + k5 r^4 + k6 r^6) = r (1 + k1 r^2 + k2 r^4 + k3 r^6) over the
// angles the image shows; OpenCV's order k1 k2 p1 p2 k3 k4 k5 k6.
cv::Mat SeedDistortion(const ModelInfo& info, const Camera& seed) {
  const CameraDomain domain = seed.Domain();
  Eigen::Vector3d corner_ray;
  double max_angle = 80 * M_PI / 180;
  if (seed.Unproject({-0.5, -0.5}, domain, &corner_ray)) {
    max_angle = std::min(max_angle, std::acos(std::clamp(corner_ray.z(), -1.0, 1.0)));
  }
  const bool rational = info.model == LensModel::kRational;
  const int terms = info.model == LensModel::kPinhole4 ? 2 : rational ? 6 : 3;
  Eigen::MatrixXd a(200, terms);
  Eigen::VectorXd b(200);
  for (int i = 0; i < 200; ++i) {
    const double angle = max_angle * (i + 1) / 200;
    const Eigen::Vector3d ray(std::sin(angle), 0, std::cos(angle));
    const double rd = seed.Distort(seed.PlaneFromCam(ray)).x();
    const double r = std::tan(angle), r2 = r * r;
    double power = r2;
    for (int k = 0; k < std::min(terms, 3); ++k, power *= r2) a(i, k) = r * power;
    power = r2;
    for (int k = 3; k < terms; ++k, power *= r2) a(i, k) = -rd * power;
    b[i] = rd - r;
  }
  const Eigen::VectorXd k = a.colPivHouseholderQr().solve(b);
  cv::Mat d = cv::Mat::zeros(1, rational ? 8 : 5, CV_64F);
  d.at<double>(0) = k[0];
  d.at<double>(1) = k[1];
  if (terms > 2) d.at<double>(4) = k[2];
  for (int j = 3; j < terms; ++j) d.at<double>(2 + j) = k[j];
  return d;
}

}  // namespace

std::string_view LensModelName(LensModel model) {
  if (model == LensModel::kAuto) return "auto";
  return Info(model).name;
}

std::optional<LensModel> LensModelFromName(std::string_view name) {
  if (name == "auto") return LensModel::kAuto;
  for (const ModelInfo& info : Models()) {
    if (info.name == name) return info.model;
  }
  return std::nullopt;
}

std::vector<LensModel> AutoCandidates() {
  std::vector<LensModel> models;
  for (const ModelInfo& info : Models()) models.push_back(info.model);
  return models;
}

LensFit FitLens(LensModel model, const BoardSpec& board, const std::vector<BoardView>& views,
                cv::Size image_size, const Camera* seed) {
  const ModelInfo& info = Info(model);
  if (views.size() < 3) throw InputError("calibration needs at least 3 views");
  const std::vector<cv::Point3f> positions = board.CornerPositions();
  std::vector<std::vector<cv::Point3f>> object_points;
  std::vector<std::vector<cv::Point2f>> image_points;
  std::vector<ViewData> data;
  for (const BoardView& v : views) {
    std::vector<cv::Point3f> points;
    ViewData d;
    for (std::size_t i = 0; i < v.corners.ids.size(); ++i) {
      const cv::Point3f& p = positions[static_cast<std::size_t>(v.corners.ids[i])];
      points.push_back(p);
      d.points.emplace_back(p.x, p.y, p.z);
      d.pixels.emplace_back(v.corners.pixels[i].x, v.corners.pixels[i].y);
    }
    object_points.push_back(std::move(points));
    image_points.push_back(v.corners.pixels);
    data.push_back(std::move(d));
  }
  LensFit fit;
  fit.model = model;
  fit.free_parameters = static_cast<int>(info.free.size());
  cv::Mat camera_matrix, distortion;
  std::vector<cv::Mat> rvecs, tvecs;
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100,
                                  DBL_EPSILON);
  try {
    if (model == LensModel::kFisheye) {
      cv::fisheye::calibrate(
          object_points, image_points, image_size, camera_matrix, distortion, rvecs, tvecs,
          cv::fisheye::CALIB_RECOMPUTE_EXTRINSIC | cv::fisheye::CALIB_FIX_SKEW, criteria);
    } else {
      int flags = model == LensModel::kPinhole4   ? cv::CALIB_FIX_K3
                  : model == LensModel::kRational ? cv::CALIB_RATIONAL_MODEL
                                                  : 0;
      if (seed != nullptr) {
        camera_matrix =
            (cv::Mat_<double>(3, 3) << seed->fx, 0, seed->cx, 0, seed->fy, seed->cy, 0, 0, 1);
        distortion = SeedDistortion(info, *seed);
        flags |= cv::CALIB_USE_INTRINSIC_GUESS;
      }
      cv::calibrateCamera(object_points, image_points, image_size, camera_matrix, distortion, rvecs,
                          tvecs, flags, criteria);
    }
    fit.camera = CameraFromOpenCv(info, camera_matrix, distortion, image_size);
  } catch (const cv::Exception& e) {
    fit.failure = e.what();
    return fit;
  } catch (const InputError& e) {
    fit.failure = e.what();  // OpenCV's camera is not a valid one (e.g. a negative focal)
    return fit;
  }
  // The errors by Sextant's projection, with OpenCV's board poses.
  std::vector<Vector6d> poses;
  double sum_squared = 0;
  std::size_t residuals = 0;
  Eigen::VectorXd r;
  for (std::size_t v = 0; v < views.size(); ++v) {
    poses.push_back(PoseVector(rvecs[v], tvecs[v]));
    Residuals(fit.camera, data[v], poses.back(), &r);
    const double view_squared = r.squaredNorm();
    fit.view_rms_px.push_back(std::sqrt(view_squared / (static_cast<double>(r.size()) / 2)));
    sum_squared += view_squared;
    residuals += static_cast<std::size_t>(r.size());
  }
  fit.rms_px = std::sqrt(sum_squared / (static_cast<double>(residuals) / 2));
  if (!std::isfinite(fit.rms_px)) {
    fit.failure = "the fitted camera does not project the board";
    return fit;
  }
  fit.std_dev = StandardDeviations(info, fit.camera, data, poses, sum_squared, residuals);
  const double n = static_cast<double>(residuals);
  const double terms = fit.free_parameters + 6.0 * static_cast<double>(views.size());
  fit.bic = n * std::log(std::max(sum_squared, 1e-300) / n) + terms * std::log(n);
  fit.ok = true;
  return fit;
}

LensChoice ChooseLens(const std::vector<LensFit>& fits) {
  const auto determined = [](const LensFit& f) {
    if (!f.ok) return false;
    const auto sd = [&](const char* name) {
      const auto it = f.std_dev.find(name);
      return it == f.std_dev.end() ? std::numeric_limits<double>::infinity() : it->second;
    };
    return sd("fx") <= kMaxFocalRelativeStdDev * f.camera.fx &&
           sd("fy") <= kMaxFocalRelativeStdDev * f.camera.fy && sd("cx") <= kMaxPrincipalStdDevPx &&
           sd("cy") <= kMaxPrincipalStdDevPx;
  };
  std::size_t lowest = fits.size();
  for (std::size_t i = 0; i < fits.size(); ++i) {
    if (determined(fits[i]) && (lowest == fits.size() || fits[i].bic < fits[lowest].bic)) {
      lowest = i;
    }
  }
  // The first in the order of preference within kEquivalentBic of the lowest: a pinhole and a
  // fisheye fit a narrow lens equally (tan t = t + t^3/3 + ..., which k1-k4 follow).
  std::size_t best = fits.size();
  if (lowest != fits.size()) {
    for (LensModel preferred : AutoCandidates()) {
      for (std::size_t i = 0; i < fits.size() && best == fits.size(); ++i) {
        if (fits[i].model == preferred && determined(fits[i]) &&
            fits[i].bic <= fits[lowest].bic + kEquivalentBic) {
          best = i;
        }
      }
    }
  }
  if (best == fits.size()) {
    std::string why;
    for (const LensFit& f : fits) {
      why += fmt::format("; {}: {}", LensModelName(f.model),
                         f.ok ? fmt::format("undetermined (fx std dev {:.3g} px)",
                                            f.std_dev.count("fx") ? f.std_dev.at("fx") : -1.0)
                              : f.failure);
    }
    throw InputError("no lens model fits the views" + why +
                     ": show the board over more of the image, from more angles");
  }
  LensChoice choice;
  choice.index = best;
  choice.reason = fmt::format(
      "{}: the first of pinhole4, pinhole5, fisheye, rational within 10 of the lowest "
      "information criterion of the determined fits ({:.3f} px RMS, {} terms)",
      LensModelName(fits[best].model), fits[best].rms_px, fits[best].free_parameters);
  return choice;
}

}  // namespace sextant::calibration
