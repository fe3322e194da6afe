#include "sextant/localize/gp3p.h"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <complex>
#include <cstddef>
#include <limits>

#include "align_points.h"

namespace sextant {
namespace {

// A polynomial in l_1 (coefficient k of l_1^k), and one in l_2 whose coefficients are
// polynomials in l_1. Fixed sizes: the octic's elimination never exceeds them.
using Poly = std::array<double, 9>;
using BiPoly = std::array<Poly, 5>;

Poly Mul(const Poly& a, const Poly& b) {
  Poly out{};
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i] == 0) continue;
    for (std::size_t j = 0; i + j < out.size(); ++j) out[i + j] += a[i] * b[j];
  }
  return out;
}

Poly Sub(const Poly& a, const Poly& b) {
  Poly out;
  for (std::size_t i = 0; i < a.size(); ++i) out[i] = a[i] - b[i];
  return out;
}

BiPoly Mul(const BiPoly& a, const BiPoly& b) {
  BiPoly out{};
  for (std::size_t i = 0; i < a.size(); ++i) {
    for (std::size_t j = 0; i + j < out.size(); ++j) {
      const Poly product = Mul(a[i], b[j]);
      for (std::size_t k = 0; k < product.size(); ++k) out[i + j][k] += product[k];
    }
  }
  return out;
}

BiPoly Sub(const BiPoly& a, const BiPoly& b) {
  BiPoly out;
  for (std::size_t i = 0; i < a.size(); ++i) out[i] = Sub(a[i], b[i]);
  return out;
}

BiPoly Add(const BiPoly& a, const BiPoly& b) {
  BiPoly out = a;
  for (std::size_t i = 0; i < a.size(); ++i) {
    for (std::size_t k = 0; k < a[i].size(); ++k) out[i][k] += b[i][k];
  }
  return out;
}

double Evaluate(const Poly& p, double x) {
  double value = 0;
  for (std::size_t k = p.size(); k-- > 0;) value = value * x + p[k];
  return value;
}

double Derivative(const Poly& p, double x) {
  double value = 0;
  for (std::size_t k = p.size(); k-- > 1;) value = value * x + static_cast<double>(k) * p[k];
  return value;
}

// The constraint between rays i and j in their depths:
// l_i^2 + l_j^2 + a l_i l_j + b l_i + c l_j + e = 0.
struct Quadric {
  double a, b, c, e;
  double Value(double li, double lj) const {
    return li * li + lj * lj + a * li * lj + b * li + c * lj + e;
  }
};

Quadric Constraint(const Eigen::Vector3d& oi, const Eigen::Vector3d& di, const Eigen::Vector3d& oj,
                   const Eigen::Vector3d& dj, double distance2) {
  const Eigen::Vector3d o = oi - oj;
  return {-2 * di.dot(dj), 2 * di.dot(o), -2 * dj.dot(o), o.squaredNorm() - distance2};
}

// The real roots of x^2 + b x + c; a slightly negative discriminant (rounding) counts as a
// double root, for Newton's method to settle.
std::array<double, 2> QuadraticRoots(double b, double c) {
  const double root = std::sqrt(std::max(0.0, b * b - 4 * c));
  // Written so that neither root cancels.
  const double q = -0.5 * (b + std::copysign(root, b));
  if (q == 0) return {0, 0};
  return {q, c / q};
}

// Newton's method on the three constraints from `l`; true when they hold to rounding.
bool Polish(const Quadric& f01, const Quadric& f02, const Quadric& f12, Eigen::Vector3d* l) {
  Eigen::Vector3d& x = *l;
  auto residual = [&] {
    return Eigen::Vector3d(f01.Value(x[0], x[1]), f02.Value(x[0], x[2]), f12.Value(x[1], x[2]));
  };
  Eigen::Vector3d r = residual();
  for (int iteration = 0; iteration < 8 && r.cwiseAbs().maxCoeff() > 1e-15; ++iteration) {
    Eigen::Matrix3d J;
    J << 2 * x[0] + f01.a * x[1] + f01.b, 2 * x[1] + f01.a * x[0] + f01.c, 0,
        2 * x[0] + f02.a * x[2] + f02.b, 0, 2 * x[2] + f02.a * x[0] + f02.c,  //
        0, 2 * x[1] + f12.a * x[2] + f12.b, 2 * x[2] + f12.a * x[1] + f12.c;
    const Eigen::Vector3d step = J.fullPivLu().solve(r);
    if (!step.allFinite()) break;
    const Eigen::Vector3d previous = x;
    x -= step;
    const Eigen::Vector3d next = residual();
    if (!(next.cwiseAbs().maxCoeff() <= r.cwiseAbs().maxCoeff())) {
      x = previous;  // diverging (a spurious start): keep the better point
      break;
    }
    r = next;
  }
  // The problem is scaled to unit side lengths, so this is a relative tolerance.
  return x.allFinite() && r.cwiseAbs().maxCoeff() < 1e-9;
}

}  // namespace

int SolveGP3P(const std::array<Eigen::Vector3d, 3>& origins,
              const std::array<Eigen::Vector3d, 3>& directions,
              const std::array<Eigen::Vector3d, 3>& X, std::array<Rigid3, 8>* body_from_world) {
  for (std::size_t i = 0; i < 3; ++i) {
    if (!origins[i].allFinite() || !directions[i].allFinite() || !X[i].allFinite()) return 0;
  }
  const double d01 = (X[0] - X[1]).squaredNorm();
  const double d02 = (X[0] - X[2]).squaredNorm();
  const double d12 = (X[1] - X[2]).squaredNorm();
  const double size2 = (d01 + d02 + d12) / 3;
  if (!(size2 > 0) || std::min({d01, d02, d12}) < 1e-20 * size2) return 0;           // coincident
  if ((X[1] - X[0]).cross(X[2] - X[0]).squaredNorm() < 1e-16 * d01 * d02) return 0;  // collinear
  std::array<Eigen::Vector3d, 3> d;
  for (std::size_t i = 0; i < 3; ++i) {
    const double norm = directions[i].norm();
    if (!(norm > 0)) return 0;
    d[i] = directions[i] / norm;
  }
  if (d[0].cross(d[1]).squaredNorm() < 1e-20 && d[0].cross(d[2]).squaredNorm() < 1e-20) {
    return 0;  // parallel rays
  }

  // Unit side lengths and origins about their mean: the polynomial's coefficients stay near 1.
  const double scale = std::sqrt(size2);
  const Eigen::Vector3d centre = (origins[0] + origins[1] + origins[2]) / 3;
  std::array<Eigen::Vector3d, 3> o;
  for (std::size_t i = 0; i < 3; ++i) o[i] = (origins[i] - centre) / scale;
  const double s2 = scale * scale;
  const Quadric f01 = Constraint(o[0], d[0], o[1], d[1], d01 / s2);
  const Quadric f02 = Constraint(o[0], d[0], o[2], d[2], d02 / s2);
  const Quadric f12 = Constraint(o[1], d[1], o[2], d[2], d12 / s2);

  // f01 and f02 as monic quadratics in l_0: l_0^2 + B1 l_0 + C1 and l_0^2 + B2 l_0 + C2, with
  // B1, C1 in l_1 and B2, C2 in l_2. Their resultant in l_0 is R(l_1, l_2) =
  // (C1 - C2)^2 + (B1 - B2)(B1 C2 - B2 C1), of total degree 4.
  BiPoly B1{}, C1{}, B2{}, C2{};
  B1[0][0] = f01.b, B1[0][1] = f01.a;
  C1[0][0] = f01.e, C1[0][1] = f01.c, C1[0][2] = 1;
  B2[0][0] = f02.b, B2[1][0] = f02.a;
  C2[0][0] = f02.e, C2[1][0] = f02.c, C2[2][0] = 1;
  const BiPoly C12 = Sub(C1, C2);
  BiPoly R = Mul(Sub(B1, B2), Sub(Mul(B1, C2), Mul(B2, C1)));
  R = Add(Mul(C12, C12), R);
  // f12 as a monic quadratic in l_2: l_2^2 + B3 l_2 + C3, B3 and C3 in l_1. R modulo f12 is
  // alpha l_2 + beta; their resultant in l_2 is the octic in l_1.
  Poly B3{}, C3{};
  B3[0] = f12.c, B3[1] = f12.a;
  C3[0] = f12.e, C3[1] = f12.b, C3[2] = 1;
  for (std::size_t k = 4; k >= 2; --k) {
    R[k - 1] = Sub(R[k - 1], Mul(R[k], B3));
    R[k - 2] = Sub(R[k - 2], Mul(R[k], C3));
  }
  const Poly& alpha = R[1];
  const Poly& beta = R[0];
  Poly octic = Mul(beta, beta);
  const Poly cross = Mul(Mul(alpha, beta), B3);
  const Poly square = Mul(Mul(alpha, alpha), C3);
  double largest = 0;
  for (std::size_t k = 0; k < octic.size(); ++k) {
    octic[k] += square[k] - cross[k];
    largest = std::max(largest, std::abs(octic[k]));
  }
  if (!(largest > 1e-14)) return 0;

  // The degree drops when solutions go to infinity (rays in one plane): a companion matrix of
  // x^(8 - degree) times the octic keeps the size fixed, its extra roots are zero depths.
  int degree = 8;
  while (degree > 0 && std::abs(octic[static_cast<std::size_t>(degree)]) <= 1e-12 * largest) {
    --degree;
  }
  if (degree == 0) return 0;
  Eigen::Matrix<double, 8, 8> companion = Eigen::Matrix<double, 8, 8>::Zero();
  const double lead = octic[static_cast<std::size_t>(degree)];
  for (int k = 0; k < degree; ++k) {
    companion(0, k) = -octic[static_cast<std::size_t>(degree - 1 - k)] / lead;
  }
  for (int k = 1; k < 8; ++k) companion(k, k - 1) = 1;
  const Eigen::EigenSolver<Eigen::Matrix<double, 8, 8>> solver(companion, false);
  if (solver.info() != Eigen::Success) return 0;

  std::array<Eigen::Vector3d, 8> found;
  int n = 0;
  const auto& values = solver.eigenvalues();
  for (int r = 0; r < 8 && n < 8; ++r) {
    const std::complex<double> value = values[r];
    if (std::abs(value.imag()) > 1e-4 * std::max(1.0, std::abs(value.real()))) continue;
    double l1 = value.real();
    for (int iteration = 0; iteration < 3; ++iteration) {
      const double slope = Derivative(octic, l1);
      if (slope == 0) break;
      const double next = l1 - Evaluate(octic, l1) / slope;
      if (!std::isfinite(next)) break;
      l1 = next;
    }
    // l_2 from f12, l_0 from f01, each a quadratic's root; the pair that best meets f02 is
    // polished (several, when more than one meets it: solutions that share l_1).
    const std::array<double, 2> l2s = QuadraticRoots(Evaluate(B3, l1), Evaluate(C3, l1));
    const std::array<double, 2> l0s =
        QuadraticRoots(f01.a * l1 + f01.b, l1 * l1 + f01.c * l1 + f01.e);
    std::array<double, 4> misfit;
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < 4; ++k) {
      misfit[k] = std::abs(f02.Value(l0s[k / 2], l2s[k % 2]));
      best = std::min(best, misfit[k]);
    }
    for (std::size_t k = 0; k < 4 && n < 8; ++k) {
      if (!(misfit[k] <= best || misfit[k] < 1e-6)) continue;
      Eigen::Vector3d l(l0s[k / 2], l1, l2s[k % 2]);
      if (!Polish(f01, f02, f12, &l) || !(l.minCoeff() > 0)) continue;
      bool duplicate = false;
      for (int m = 0; m < n && !duplicate; ++m) {
        duplicate = (found[static_cast<std::size_t>(m)] - l).cwiseAbs().maxCoeff() < 1e-9;
      }
      if (duplicate) continue;
      std::array<Eigen::Vector3d, 3> in_body;
      for (std::size_t i = 0; i < 3; ++i) in_body[i] = origins[i] + scale * l[i] * d[i];
      const Rigid3 pose = AlignPoints(X, in_body);
      if (!pose.rotation.coeffs().allFinite() || !pose.translation.allFinite()) continue;
      found[static_cast<std::size_t>(n)] = l;
      (*body_from_world)[static_cast<std::size_t>(n++)] = pose;
    }
  }
  return n;
}

}  // namespace sextant
