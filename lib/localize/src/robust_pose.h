// What the single-camera and the rig pose estimators share: the pixel error of a bearing,
// LO-RANSAC with MSAC scoring, Levenberg-Marquardt with a Cauchy loss, and the covariance and
// verdict at the optimum. One home, so that both estimators judge a pose the same way.
//
// The templates take a Problem: correspondences and how a pose maps them to pixel errors,
//   std::size_t size() const;
//   double SquaredError(const Rigid3& pose, std::size_t i) const;  // px^2, inf when behind
//   bool Linearize(const Rigid3& pose, std::size_t i, Eigen::Vector2d* residual,
//                  Eigen::Matrix<double, 2, 6>* jacobian) const;
// with the Jacobian with respect to [w, dt] of ApplyUpdate(pose, [w, dt]).
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include "sextant/core/rigid3.h"
#include "sextant/localize/absolute_pose.h"

namespace sextant::robust_pose {

// Squared pixel error of the camera point p seen along o; infinite when p is 90 degrees or more
// away from the observed ray.
inline double SquaredPixelError(const BearingObservation& o, const Eigen::Vector3d& p) {
  const double along = o.ray.dot(p);
  if (!(along > 0)) return std::numeric_limits<double>::infinity();
  return (o.jacobian * p).squaredNorm() / (along * along);
}

// The pixel residual of the camera point p and its derivative with respect to p.
inline bool PixelResidual(const BearingObservation& o, const Eigen::Vector3d& p,
                          Eigen::Vector2d* residual, Eigen::Matrix<double, 2, 3>* d_residual) {
  const double along = o.ray.dot(p);
  if (!(along > 1e-12 * p.norm())) return false;
  *residual = o.jacobian * p / along;
  // d residual / d p = (J - residual b^T) / (b . p).
  *d_residual = (o.jacobian - *residual * o.ray.transpose()) / along;
  return true;
}

Eigen::Matrix3d Skew(const Eigen::Vector3d& v);

// R <- exp(w) R, t <- t + dt for delta = [w, dt]: the parametrisation of every Problem.
Rigid3 ApplyUpdate(const Rigid3& pose, const Eigen::Matrix<double, 6, 1>& delta);

// xorshift64*: fast, deterministic, no allocation.
std::uint64_t NextRandom(std::uint64_t* state);

PoseVerdict Verdict(const PoseEstimationOptions& options, int num_inliers, double rms_error_px);

// The correspondences of `problem` listed in `indices`.
template <class Problem>
struct Subset {
  const Problem& problem;
  std::span<const std::uint32_t> indices;

  std::size_t size() const { return indices.size(); }
  double SquaredError(const Rigid3& pose, std::size_t i) const {
    return problem.SquaredError(pose, indices[i]);
  }
  bool Linearize(const Rigid3& pose, std::size_t i, Eigen::Vector2d* residual,
                 Eigen::Matrix<double, 2, 6>* jacobian) const {
    return problem.Linearize(pose, indices[i], residual, jacobian);
  }
};

// The correspondences within `threshold2` of `pose`, into `indices` (reserved by the caller).
template <class Problem>
Subset<Problem> Inliers(const Problem& problem, const Rigid3& pose, double threshold2,
                        std::vector<std::uint32_t>* indices) {
  indices->clear();
  for (std::size_t i = 0; i < problem.size(); ++i) {
    if (problem.SquaredError(pose, i) < threshold2) {
      indices->push_back(static_cast<std::uint32_t>(i));
    }
  }
  return {problem, *indices};
}

// The MSAC cost of `pose` and its inlier count. Stops as soon as the cost reaches `bound` (the
// best so far), since such a pose is rejected anyway: the returned cost is then only at least
// `bound`, and the count partial.
template <class Problem>
double Score(const Problem& problem, const Rigid3& pose, double threshold2, int* inliers,
             double bound = std::numeric_limits<double>::infinity()) {
  double cost = 0;
  int count = 0;
  for (std::size_t i = 0; i < problem.size() && cost < bound; ++i) {
    const double e2 = problem.SquaredError(pose, i);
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

// Levenberg-Marquardt from `pose` over every correspondence of `problem`, Cauchy loss of
// `scale` pixels, at most `iterations` steps.
template <class Problem>
Rigid3 Refine(const Problem& problem, Rigid3 pose, double scale, int iterations) {
  const double scale2 = scale * scale;
  auto cost_of = [&](const Rigid3& p) {
    double cost = 0;
    for (std::size_t i = 0; i < problem.size(); ++i) {
      cost += std::log1p(problem.SquaredError(p, i) / scale2);  // Cauchy
    }
    return cost;
  };
  double cost = cost_of(pose);
  double lambda = 1e-3;
  for (int iteration = 0; iteration < iterations; ++iteration) {
    Matrix6d H = Matrix6d::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    Eigen::Vector2d r;
    Eigen::Matrix<double, 2, 6> J;
    for (std::size_t i = 0; i < problem.size(); ++i) {
      if (!problem.Linearize(pose, i, &r, &J)) continue;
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

struct RansacResult {
  Rigid3 pose;
  int inliers = 0;
  int iterations = 0;
};

// LO-RANSAC over minimal samples of 3 distinct correspondences. `solve(sample, candidates)`
// writes up to kMaxSolutions poses for the sample (std::array<std::size_t, 3>) and returns
// their number. Each new best hypothesis is refitted on its inliers and kept if it scores
// better. Stops at the options' confidence, and once it has drawn enough hypotheses to have
// found a pose with min_inliers_weak inliers: searching longer could only find poses that are
// rejected, which bounds hopeless frames (a wrong prior, a view off the map). `indices` is the
// caller's buffer, reserved to problem.size().
template <std::size_t kMaxSolutions, class Problem, class Solve>
RansacResult LoRansac(const Problem& problem, const PoseEstimationOptions& options,
                      std::uint64_t* rng, std::vector<std::uint32_t>* indices, Solve&& solve,
                      double min_inlier_ratio = 0) {
  const std::size_t n = problem.size();
  const double threshold2 = options.max_error_px * options.max_error_px;
  std::array<Rigid3, kMaxSolutions> candidates;
  RansacResult best;
  double best_cost = std::numeric_limits<double>::infinity();
  const double log_failure = std::log(1 - options.confidence);
  // Hypotheses needed to draw an all-inlier sample at this inlier ratio, with the confidence.
  const auto iterations_for = [&](double inlier_ratio) {
    const double all_inlier_sample = std::pow(inlier_ratio, 3);
    if (all_inlier_sample >= 1) return 0;
    if (!(all_inlier_sample > 0)) return options.max_iterations;
    return static_cast<int>(std::min<double>(
        options.max_iterations, std::ceil(log_failure / std::log1p(-all_inlier_sample))));
  };
  // Enough hypotheses to find a pose with min_inliers_weak inliers, or with min_inlier_ratio of
  // them when that is more (a guided attempt gives up sooner: AbsolutePoseEstimator::Estimate).
  const int cap = iterations_for(std::min(
      1.0, std::max(min_inlier_ratio,
                    static_cast<double>(options.min_inliers_weak) / static_cast<double>(n))));
  int needed = cap;
  int iteration = 0;
  for (; iteration < std::max(needed, options.min_iterations); ++iteration) {
    std::array<std::size_t, 3> sample;
    sample[0] = NextRandom(rng) % n;
    do sample[1] = NextRandom(rng) % n;
    while (sample[1] == sample[0]);
    do sample[2] = NextRandom(rng) % n;
    while (sample[2] == sample[0] || sample[2] == sample[1]);
    const int solutions = solve(sample, &candidates);
    for (int s = 0; s < solutions; ++s) {
      const Rigid3& candidate = candidates[static_cast<std::size_t>(s)];
      int count = 0;
      const double cost = Score(problem, candidate, threshold2, &count, best_cost);
      if (cost >= best_cost) continue;
      best.pose = candidate;
      best_cost = cost;
      best.inliers = count;
      if (count >= 6) {
        const Rigid3 refined = Refine(Inliers(problem, best.pose, threshold2, indices), best.pose,
                                      options.max_error_px, options.refinement_iterations);
        int refined_count = 0;
        const double refined_cost = Score(problem, refined, threshold2, &refined_count, best_cost);
        if (refined_cost < best_cost) {
          best.pose = refined;
          best_cost = refined_cost;
          best.inliers = refined_count;
        }
      }
      needed =
          std::min(cap, iterations_for(static_cast<double>(best.inliers) / static_cast<double>(n)));
    }
  }
  best.iterations = iteration;
  return best;
}

// The final refinement over all inliers with the robust loss, twice (the inlier set can grow).
template <class Problem>
Rigid3 RefineOnInliers(const Problem& problem, const PoseEstimationOptions& options, Rigid3 pose,
                       std::vector<std::uint32_t>* indices) {
  const double threshold2 = options.max_error_px * options.max_error_px;
  for (int round = 0; round < 2; ++round) {
    pose = Refine(Inliers(problem, pose, threshold2, indices), pose, options.robust_scale_px,
                  options.refinement_iterations);
  }
  return pose;
}

struct Fit {
  Matrix6d covariance = Matrix6d::Zero();
  int num_inliers = 0;
  double rms_error_px = 0;
  PoseVerdict verdict = PoseVerdict::kLost;
};

// Inliers, RMS error, covariance (sigma^2 (J^T J)^-1, in the Problem's parametrisation) and
// verdict at `pose`. `flags` (optional, sized to the problem) receives one inlier flag per
// correspondence; `counted(i)` is called for each inlier that enters the covariance.
template <class Problem, class Counted>
Fit Judge(const Problem& problem, const PoseEstimationOptions& options, const Rigid3& pose,
          std::vector<std::uint8_t>* flags, Counted&& counted) {
  const double threshold2 = options.max_error_px * options.max_error_px;
  Matrix6d information = Matrix6d::Zero();
  double sum_squared = 0;
  int count = 0;
  Eigen::Vector2d r;
  Eigen::Matrix<double, 2, 6> J;
  for (std::size_t i = 0; i < problem.size(); ++i) {
    const double e2 = problem.SquaredError(pose, i);
    const bool inlier = e2 < threshold2;
    if (flags) (*flags)[i] = inlier;
    if (!inlier || !problem.Linearize(pose, i, &r, &J)) continue;
    information.noalias() += J.transpose() * J;
    sum_squared += e2;
    ++count;
    counted(i);
  }
  Fit fit;
  fit.num_inliers = count;
  fit.rms_error_px = count > 0 ? std::sqrt(sum_squared / count) : 0;
  if (count > 3) {
    const double variance = sum_squared / std::max(1, 2 * count - 6);
    fit.covariance = variance * information.inverse();
  }
  fit.verdict = Verdict(options, count, fit.rms_error_px);
  return fit;
}

}  // namespace sextant::robust_pose
