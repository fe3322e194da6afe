#include "sextant/localize/p3p.h"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <complex>
#include <cstddef>

#include "align_points.h"

namespace sextant {
namespace {

// Real roots of c4 x^4 + c3 x^3 + c2 x^2 + c1 x + c0, by the companion matrix's eigenvalues,
// each polished by Newton's method.
int SolveQuartic(double c4, double c3, double c2, double c1, double c0,
                 std::array<double, 4>* roots) {
  if (std::abs(c4) < 1e-14 * (std::abs(c3) + std::abs(c2) + std::abs(c1) + std::abs(c0))) return 0;
  Eigen::Matrix4d companion = Eigen::Matrix4d::Zero();
  companion(0, 0) = -c3 / c4;
  companion(0, 1) = -c2 / c4;
  companion(0, 2) = -c1 / c4;
  companion(0, 3) = -c0 / c4;
  companion(1, 0) = companion(2, 1) = companion(3, 2) = 1;
  const Eigen::EigenSolver<Eigen::Matrix4d> solver(companion, false);
  if (solver.info() != Eigen::Success) return 0;
  int n = 0;
  const auto& values = solver.eigenvalues();
  for (int i = 0; i < 4; ++i) {
    const double scale = std::max(1.0, std::abs(values[i].real()));
    if (std::abs(values[i].imag()) > 1e-6 * scale) continue;
    double x = values[i].real();
    for (int iteration = 0; iteration < 4; ++iteration) {
      const double f = (((c4 * x + c3) * x + c2) * x + c1) * x + c0;
      const double df = ((4 * c4 * x + 3 * c3) * x + 2 * c2) * x + c1;
      if (df == 0) break;
      x -= f / df;
    }
    (*roots)[static_cast<std::size_t>(n++)] = x;
  }
  return n;
}

}  // namespace

Rigid3 AlignPoints(const std::array<Eigen::Vector3d, 3>& from,
                   const std::array<Eigen::Vector3d, 3>& to) {
  const Eigen::Vector3d from_mean = (from[0] + from[1] + from[2]) / 3;
  const Eigen::Vector3d to_mean = (to[0] + to[1] + to[2]) / 3;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (int i = 0; i < 3; ++i)
    covariance += (to[static_cast<std::size_t>(i)] - to_mean) *
                  (from[static_cast<std::size_t>(i)] - from_mean).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance,
                                              Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) d(2, 2) = -1;
  const Eigen::Matrix3d rotation = svd.matrixU() * d * svd.matrixV().transpose();
  return {Eigen::Quaterniond(rotation).normalized(), to_mean - rotation * from_mean};
}

int SolveP3P(const std::array<Eigen::Vector3d, 3>& j, const std::array<Eigen::Vector3d, 3>& X,
             std::array<Rigid3, 4>* poses) {
  // Side lengths opposite each point and the angles between the rays (Haralick's notation).
  const double a2 = (X[1] - X[2]).squaredNorm();
  const double b2 = (X[0] - X[2]).squaredNorm();
  const double c2 = (X[0] - X[1]).squaredNorm();
  if (a2 < 1e-20 || b2 < 1e-20 || c2 < 1e-20) return 0;
  if ((X[1] - X[0]).cross(X[2] - X[0]).squaredNorm() < 1e-20 * b2 * c2) return 0;  // collinear
  const double cos_alpha = j[1].dot(j[2]);
  const double cos_beta = j[0].dot(j[2]);
  const double cos_gamma = j[0].dot(j[1]);

  const double p = (a2 - c2) / b2;  // (a^2 - c^2) / b^2
  const double q = (a2 + c2) / b2;
  const double r = (b2 - c2) / b2;
  const double s = (b2 - a2) / b2;
  const double ca2 = cos_alpha * cos_alpha, cb2 = cos_beta * cos_beta, cg2 = cos_gamma * cos_gamma;
  const double A4 = (p - 1) * (p - 1) - 4 * c2 / b2 * ca2;
  const double A3 =
      4 * (p * (1 - p) * cos_beta - (1 - q) * cos_alpha * cos_gamma + 2 * c2 / b2 * ca2 * cos_beta);
  const double A2 = 2 * (p * p - 1 + 2 * p * p * cb2 + 2 * r * ca2 -
                         4 * q * cos_alpha * cos_beta * cos_gamma + 2 * s * cg2);
  const double A1 = 4 * (-p * (1 + p) * cos_beta + 2 * a2 / b2 * cg2 * cos_beta -
                         (1 - q) * cos_alpha * cos_gamma);
  const double A0 = (1 + p) * (1 + p) - 4 * a2 / b2 * cg2;

  std::array<double, 4> roots{};
  const int num_roots = SolveQuartic(A4, A3, A2, A1, A0, &roots);
  int n = 0;
  for (int k = 0; k < num_roots; ++k) {
    const double v = roots[static_cast<std::size_t>(k)];
    if (!(v > 0)) continue;
    const double denominator = 2 * (cos_gamma - v * cos_alpha);
    if (std::abs(denominator) < 1e-12) continue;
    const double u = ((-1 + p) * v * v - 2 * p * cos_beta * v + 1 + p) / denominator;
    if (!(u > 0)) continue;
    const double s1_squared = b2 / (1 + v * v - 2 * v * cos_beta);
    if (!(s1_squared > 0)) continue;
    const double s1 = std::sqrt(s1_squared);
    const std::array<Eigen::Vector3d, 3> in_camera = {s1 * j[0], u * s1 * j[1], v * s1 * j[2]};
    (*poses)[static_cast<std::size_t>(n++)] = AlignPoints(X, in_camera);
  }
  return n;
}

}  // namespace sextant
