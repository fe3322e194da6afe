#include "sextant/localize/absolute_pose.h"

#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include "sextant/core/error.h"
#include "sextant/localize/p3p.h"

namespace sextant {

void PoseEstimationOptions::Check() const {
  auto fail = [](const std::string& what) { throw InputError("pose estimation option " + what); };
  if (!(max_error_px > 0)) fail(fmt::format("max_error_px must be > 0, got {}", max_error_px));
  if (!(confidence > 0 && confidence < 1)) fail("confidence must be in (0, 1)");
  if (min_iterations < 1 || max_iterations < min_iterations) {
    fail("iterations: need 1 <= min_iterations <= max_iterations");
  }
  if (!(robust_scale_px > 0)) fail("robust_scale_px must be > 0");
  if (refinement_iterations < 0) fail("refinement_iterations must be >= 0");
  if (min_inliers_weak < 4 || min_inliers_ok < min_inliers_weak) {
    fail("need 4 <= min_inliers_weak <= min_inliers_ok");
  }
  if (!(max_rms_ok_px > 0)) fail("max_rms_ok_px must be > 0");
  if (!(rms_ok_per_map_error >= 0 && rms_ok_per_map_error < 100)) {
    fail(fmt::format("rms_ok_per_map_error must be in [0, 100), got {}", rms_ok_per_map_error));
  }
}

std::string_view PoseVerdictName(PoseVerdict verdict) {
  switch (verdict) {
    case PoseVerdict::kOk:
      return "ok";
    case PoseVerdict::kWeak:
      return "weak";
    case PoseVerdict::kLost:
      return "lost";
  }
  return "?";
}

AbsolutePoseEstimator::AbsolutePoseEstimator(const PoseEstimationOptions& options,
                                             std::size_t capacity)
    : options_(options), rng_state_(options.seed | 1) {
  options_.Check();
  squared_errors_.reserve(capacity);
  inlier_observations_.reserve(capacity);
  inlier_points_.reserve(capacity);
}

std::uint64_t AbsolutePoseEstimator::NextRandom() {
  // xorshift64*: fast, deterministic, no allocation.
  rng_state_ ^= rng_state_ >> 12;
  rng_state_ ^= rng_state_ << 25;
  rng_state_ ^= rng_state_ >> 27;
  return rng_state_ * 0x2545F4914F6CDD1DULL;
}

namespace {

// Squared pixel error of one correspondence; infinite when the point is 90 degrees or more
// away from the observed ray.
double SquaredError(const Rigid3& pose, const BearingObservation& o, const Eigen::Vector3d& X) {
  const Eigen::Vector3d p = pose * X;
  const double along = o.ray.dot(p);
  if (!(along > 0)) return std::numeric_limits<double>::infinity();
  return (o.jacobian * p).squaredNorm() / (along * along);
}

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// Residual (pixels) and its Jacobian with respect to [w, dt] (left perturbation).
bool Linearize(const Rigid3& pose, const BearingObservation& o, const Eigen::Vector3d& X,
               Eigen::Vector2d* residual, Eigen::Matrix<double, 2, 6>* jacobian) {
  const Eigen::Vector3d rotated = pose.rotation * X;
  const Eigen::Vector3d p = rotated + pose.translation;
  const double along = o.ray.dot(p);
  if (!(along > 1e-12 * p.norm())) return false;
  *residual = o.jacobian * p / along;
  // d residual / d p = (J - residual b^T) / (b . p).
  const Eigen::Matrix<double, 2, 3> d_residual =
      (o.jacobian - *residual * o.ray.transpose()) / along;
  jacobian->leftCols<3>() = d_residual * -Skew(rotated);  // d p / d w = -[R X]x
  jacobian->rightCols<3>() = d_residual;
  return true;
}

Rigid3 ApplyUpdate(const Rigid3& pose, const Eigen::Matrix<double, 6, 1>& delta) {
  const Eigen::Vector3d w = delta.head<3>();
  const double angle = w.norm();
  const Eigen::Quaterniond dq =
      angle > 1e-15 ? Eigen::Quaterniond(Eigen::AngleAxisd(angle, w / angle))
                    : Eigen::Quaterniond(1, w.x() / 2, w.y() / 2, w.z() / 2).normalized();
  // R <- exp(w) R, t <- t + dt: the parametrisation the Jacobian of Linearize() uses.
  return {(dq * pose.rotation).normalized(), pose.translation + delta.tail<3>()};
}

}  // namespace

bool ObservePixel(const Camera& camera, const CameraDomain& domain, const Eigen::Vector2d& pixel,
                  BearingObservation* observation) {
  if (!camera.Unproject(pixel, domain, &observation->ray)) return false;
  observation->jacobian = camera.ImageFromCamJacobian(observation->ray);
  return observation->jacobian.allFinite();
}

BearingObservation PinholeObservation(const Eigen::Vector2d& normalized, double fx, double fy) {
  BearingObservation o;
  o.ray = normalized.homogeneous().normalized();
  const double iz = 1 / o.ray.z();
  o.jacobian << fx * iz, 0, -fx * o.ray.x() * iz * iz, 0, fy * iz, -fy * o.ray.y() * iz * iz;
  return o;
}

double AbsolutePoseEstimator::Score(const Rigid3& pose, std::span<const BearingObservation> x,
                                    std::span<const Eigen::Vector3d> X, int* inliers,
                                    double bound) {
  const double threshold2 = options_.max_error_px * options_.max_error_px;
  double cost = 0;
  int count = 0;
  for (std::size_t i = 0; i < x.size() && cost < bound; ++i) {
    const double e2 = SquaredError(pose, x[i], X[i]);
    if (e2 < threshold2) {
      cost += e2;
      ++count;
    } else {
      cost += threshold2;
    }
  }
  *inliers = count;
  return cost;
}

Rigid3 AbsolutePoseEstimator::Refine(std::span<const BearingObservation> x,
                                     std::span<const Eigen::Vector3d> X, Rigid3 pose,
                                     double scale) const {
  const double scale2 = scale * scale;
  auto cost_of = [&](const Rigid3& p) {
    double cost = 0;
    for (std::size_t i = 0; i < x.size(); ++i) {
      cost += std::log1p(SquaredError(p, x[i], X[i]) / scale2);  // Cauchy
    }
    return cost;
  };
  double cost = cost_of(pose);
  double lambda = 1e-3;
  for (int iteration = 0; iteration < options_.refinement_iterations; ++iteration) {
    Matrix6d H = Matrix6d::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    Eigen::Vector2d r;
    Eigen::Matrix<double, 2, 6> J;
    for (std::size_t i = 0; i < x.size(); ++i) {
      if (!Linearize(pose, x[i], X[i], &r, &J)) continue;
      const double weight = 1.0 / (1.0 + r.squaredNorm() / scale2);  // IRLS weight of Cauchy
      H.noalias() += weight * J.transpose() * J;
      g.noalias() += weight * J.transpose() * r;
    }
    bool improved = false;
    for (int attempt = 0; attempt < 10 && !improved; ++attempt) {
      Matrix6d damped = H;
      damped.diagonal() *= 1 + lambda;
      const Eigen::Matrix<double, 6, 1> delta = -damped.ldlt().solve(g);
      if (!delta.allFinite()) break;
      const Rigid3 candidate = ApplyUpdate(pose, delta);
      const double candidate_cost = cost_of(candidate);
      if (candidate_cost < cost) {
        const bool converged = cost - candidate_cost < 1e-12 * (1 + cost) || delta.norm() < 1e-12;
        pose = candidate;
        cost = candidate_cost;
        lambda = std::max(1e-9, lambda / 10);
        improved = true;
        if (converged) return pose;
      } else {
        lambda *= 10;
      }
    }
    if (!improved) break;
  }
  return pose;
}

bool AbsolutePoseEstimator::Estimate(std::span<const BearingObservation> x,
                                     std::span<const Eigen::Vector3d> X, PoseEstimate* estimate,
                                     std::vector<std::uint8_t>* inliers) {
  *estimate = PoseEstimate{};
  const std::size_t n = x.size();
  if (inliers) inliers->assign(n, 0);
  if (n < 4 || X.size() != n) return false;

  std::array<Eigen::Vector3d, 3> bearings, sample_points;
  std::array<Rigid3, 4> candidates;
  Rigid3 best;
  double best_cost = std::numeric_limits<double>::infinity();
  int best_inliers = 0;
  const double log_failure = std::log(1 - options_.confidence);
  // Hypotheses needed to draw an all-inlier sample at this inlier ratio, with the confidence.
  const auto iterations_for = [&](double inlier_ratio) {
    const double all_inlier_sample = std::pow(inlier_ratio, 3);
    if (all_inlier_sample >= 1) return 0;
    if (!(all_inlier_sample > 0)) return options_.max_iterations;
    return static_cast<int>(std::min<double>(
        options_.max_iterations, std::ceil(log_failure / std::log1p(-all_inlier_sample))));
  };
  // Searching longer than it takes to find the weakest pose that would still be accepted
  // (min_inliers_weak inliers) could only find poses that are rejected: that bounds hopeless
  // frames (a wrong prior, a view off the map) to a few thousand hypotheses.
  const int cap = iterations_for(
      std::min(1.0, static_cast<double>(options_.min_inliers_weak) / static_cast<double>(n)));
  int needed = cap;
  int iteration = 0;
  for (; iteration < std::max(needed, options_.min_iterations); ++iteration) {
    std::size_t index[3];
    index[0] = NextRandom() % n;
    do index[1] = NextRandom() % n;
    while (index[1] == index[0]);
    do index[2] = NextRandom() % n;
    while (index[2] == index[0] || index[2] == index[1]);
    for (int k = 0; k < 3; ++k) {
      bearings[static_cast<std::size_t>(k)] = x[index[k]].ray;
      sample_points[static_cast<std::size_t>(k)] = X[index[k]];
    }
    const int solutions = SolveP3P(bearings, sample_points, &candidates);
    for (int s = 0; s < solutions; ++s) {
      int count = 0;
      const double cost = Score(candidates[static_cast<std::size_t>(s)], x, X, &count, best_cost);
      if (cost >= best_cost) continue;
      best = candidates[static_cast<std::size_t>(s)];
      best_cost = cost;
      best_inliers = count;
      // Local optimisation: refit on the inliers of the new best, keep it if it scores better.
      if (count >= 6) {
        inlier_observations_.clear();
        inlier_points_.clear();
        const double threshold2 = options_.max_error_px * options_.max_error_px;
        for (std::size_t i = 0; i < n; ++i) {
          if (SquaredError(best, x[i], X[i]) < threshold2) {
            inlier_observations_.push_back(x[i]);
            inlier_points_.push_back(X[i]);
          }
        }
        const Rigid3 refined =
            Refine(inlier_observations_, inlier_points_, best, options_.max_error_px);
        int refined_count = 0;
        const double refined_cost = Score(refined, x, X, &refined_count, best_cost);
        if (refined_cost < best_cost) {
          best = refined;
          best_cost = refined_cost;
          best_inliers = refined_count;
        }
      }
      needed =
          std::min(cap, iterations_for(static_cast<double>(best_inliers) / static_cast<double>(n)));
    }
  }
  estimate->iterations = iteration;
  if (best_inliers < 4) return false;

  // Final refinement over all inliers with the robust loss, twice (the inlier set can grow).
  const double threshold2 = options_.max_error_px * options_.max_error_px;
  for (int round = 0; round < 2; ++round) {
    inlier_observations_.clear();
    inlier_points_.clear();
    for (std::size_t i = 0; i < n; ++i) {
      if (SquaredError(best, x[i], X[i]) < threshold2) {
        inlier_observations_.push_back(x[i]);
        inlier_points_.push_back(X[i]);
      }
    }
    best = Refine(inlier_observations_, inlier_points_, best, options_.robust_scale_px);
  }

  // Inliers, RMS error and covariance at the optimum.
  Matrix6d information = Matrix6d::Zero();
  double sum_squared = 0;
  int count = 0;
  Eigen::Vector2d r;
  Eigen::Matrix<double, 2, 6> J;
  for (std::size_t i = 0; i < n; ++i) {
    const double e2 = SquaredError(best, x[i], X[i]);
    const bool inlier = e2 < threshold2;
    if (inliers) (*inliers)[i] = inlier;
    if (!inlier || !Linearize(best, x[i], X[i], &r, &J)) continue;
    information.noalias() += J.transpose() * J;
    sum_squared += e2;
    ++count;
  }
  estimate->cam_from_world = best;
  estimate->num_inliers = count;
  estimate->rms_error_px = count > 0 ? std::sqrt(sum_squared / count) : 0;
  if (count > 3) {
    const double variance = sum_squared / std::max(1, 2 * count - 6);
    estimate->covariance = variance * information.inverse();
  }
  if (count >= options_.min_inliers_ok && estimate->rms_error_px <= options_.max_rms_ok_px) {
    estimate->verdict = PoseVerdict::kOk;
  } else if (count >= options_.min_inliers_weak) {
    estimate->verdict = PoseVerdict::kWeak;
  } else {
    estimate->verdict = PoseVerdict::kLost;
  }
  return estimate->verdict != PoseVerdict::kLost;
}

}  // namespace sextant
