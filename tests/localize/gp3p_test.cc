#include "sextant/localize/gp3p.h"

#include <gtest/gtest.h>

#include <random>

#include "sextant/localize/p3p.h"
#include "sextant/testing/alloc_counter.h"

namespace sextant {
namespace {

// Three rays of a rig and the world points they see, with the true body_from_world.
struct RigProblem {
  Rigid3 truth;
  std::array<Eigen::Vector3d, 3> origins, directions, points;
};

Eigen::Quaterniond RandomRotation(std::mt19937& rng) {
  std::normal_distribution<double> n(0, 1);
  const double w = n(rng), x = n(rng), y = n(rng), z = n(rng);
  return Eigen::Quaterniond(w, x, y, z).normalized();
}

// Three draws in order (the order of a call's arguments is unspecified, and the problems must be
// the same on every architecture).
template <class Distribution>
Eigen::Vector3d Draw3(std::mt19937& rng, Distribution& distribution) {
  const double x = distribution(rng), y = distribution(rng), z = distribution(rng);
  return {x, y, z};
}

// Cameras within 1 m of the body's origin, turned at random; ray i comes from camera
// camera_of[i]; its point 1-6 m in front of that camera, within 60 degrees of its axis.
RigProblem MakeRig(std::mt19937& rng, std::array<int, 3> camera_of) {
  std::uniform_real_distribution<double> u(-1, 1), depth(1, 6);
  std::array<Rigid3, 3> body_from_cam;
  for (Rigid3& camera : body_from_cam) {
    camera.rotation = RandomRotation(rng);
    camera.translation = Draw3(rng, u);
  }
  RigProblem p;
  p.truth.rotation = RandomRotation(rng);
  p.truth.translation = 3 * Draw3(rng, u);
  const Rigid3 world_from_body = p.truth.Inverse();
  for (std::size_t i = 0; i < 3; ++i) {
    const Rigid3& camera = body_from_cam[static_cast<std::size_t>(camera_of[i])];
    const double x = 0.6 * u(rng), y = 0.6 * u(rng);
    const Eigen::Vector3d ray = Eigen::Vector3d(x, y, 1).normalized();
    const Eigen::Vector3d in_cam = depth(rng) * ray;
    p.origins[i] = camera.translation;
    p.directions[i] = camera.rotation * ray;
    p.points[i] = world_from_body * (camera * in_cam);
  }
  return p;
}

double PoseError(const Rigid3& a, const Rigid3& b) {
  return std::max(a.rotation.angularDistance(b.rotation), (a.translation - b.translation).norm());
}

// The largest distance of a world point, moved into the body, from its ray (and infinite when
// it lies behind the ray's origin).
double RayDistance(const RigProblem& p, const Rigid3& pose) {
  double worst = 0;
  for (std::size_t i = 0; i < 3; ++i) {
    const Eigen::Vector3d v = pose * p.points[i] - p.origins[i];
    if (!(v.dot(p.directions[i]) > 0)) return std::numeric_limits<double>::infinity();
    worst = std::max(worst, v.cross(p.directions[i]).norm());
  }
  return worst;
}

// Returns how many of `trials` rigs recover the truth to 1e-8; every solution must be valid.
int CountRecovered(std::mt19937& rng, std::array<int, 3> camera_of, int trials) {
  int recovered = 0;
  for (int trial = 0; trial < trials; ++trial) {
    const RigProblem p = MakeRig(rng, camera_of);
    std::array<Rigid3, 8> poses;
    const int n = SolveGP3P(p.origins, p.directions, p.points, &poses);
    double best = 1e9;
    for (int k = 0; k < n; ++k) {
      EXPECT_LT(RayDistance(p, poses[k]), 1e-7) << "trial " << trial << " solution " << k;
      best = std::min(best, PoseError(poses[k], p.truth));
    }
    recovered += best < 1e-8;
  }
  return recovered;
}

TEST(GP3PTest, RecoversRandomRigPosesExactly) {
  std::mt19937 rng(3);
  constexpr int kTrials = 1000;
  EXPECT_GE(CountRecovered(rng, {0, 1, 2}, kTrials), kTrials - 5);  // 1000 of 1000 measured
}

TEST(GP3PTest, TwoRaysFromOneCamera) {
  std::mt19937 rng(4);
  constexpr int kTrials = 500;
  EXPECT_GE(CountRecovered(rng, {0, 0, 1}, kTrials), kTrials - 3);  // 500 of 500 measured
  EXPECT_GE(CountRecovered(rng, {2, 1, 1}, kTrials), kTrials - 3);
}

TEST(GP3PTest, ACentralRigAgreesWithP3P) {
  std::mt19937 rng(5);
  constexpr int kTrials = 500;
  int recovered = 0, agreeing = 0;
  for (int trial = 0; trial < kTrials; ++trial) {
    const RigProblem p = MakeRig(rng, {1, 1, 1});
    std::array<Rigid3, 8> rig_poses;
    const int n = SolveGP3P(p.origins, p.directions, p.points, &rig_poses);
    // The same rays as one camera with the body's axes at their common origin.
    std::array<Rigid3, 4> camera_poses;
    const int m = SolveP3P(p.directions, p.points, &camera_poses);
    const Eigen::Vector3d centre = p.origins[0];
    int matched = 0;
    for (int k = 0; k < m; ++k) {
      Rigid3 in_body = camera_poses[k];
      in_body.translation += centre;
      for (int j = 0; j < n; ++j) {
        if (PoseError(in_body, rig_poses[j]) < 1e-7) {
          ++matched;
          break;
        }
      }
    }
    agreeing += n == m && matched == m;
    double best = 1e9;
    for (int k = 0; k < n; ++k) best = std::min(best, PoseError(rig_poses[k], p.truth));
    recovered += best < 1e-8;
  }
  EXPECT_GE(recovered, kTrials - 3);
  EXPECT_GE(agreeing, kTrials - 5);  // near-double roots may be kept by one and not the other
}

TEST(GP3PTest, RaysInOnePlaneAreNotDegenerate) {
  // A horizontal rig of three cameras seeing points at its own height: every ray lies in the
  // plane z = 0, so solutions sit at infinity and the octic's degree drops (to 4, measured).
  std::mt19937 rng(6);
  std::uniform_real_distribution<double> u(-1, 1);
  int recovered = 0;
  constexpr int kTrials = 200;
  for (int trial = 0; trial < kTrials; ++trial) {
    RigProblem p;
    p.truth.rotation = RandomRotation(rng);
    p.truth.translation = Draw3(rng, u);
    for (std::size_t i = 0; i < 3; ++i) {
      const double angle = 2 * M_PI * static_cast<double>(i) / 3;
      p.origins[i] = 0.3 * Eigen::Vector3d(std::cos(angle), std::sin(angle), 0);
      const double turn = angle + 0.5 * u(rng);
      p.directions[i] = Eigen::Vector3d(std::cos(turn), std::sin(turn), 0);
      const Eigen::Vector3d in_body = p.origins[i] + (3 + 2 * u(rng)) * p.directions[i];
      p.points[i] = p.truth.Inverse() * in_body;
    }
    std::array<Rigid3, 8> poses;
    const int n = SolveGP3P(p.origins, p.directions, p.points, &poses);
    double best = 1e9;
    for (int k = 0; k < n; ++k) {
      EXPECT_LT(RayDistance(p, poses[k]), 1e-7);
      best = std::min(best, PoseError(poses[k], p.truth));
    }
    recovered += best < 1e-8;
  }
  EXPECT_GE(recovered, kTrials - 2);
}

// Every pose returned is finite and valid; degenerate input gives none.
void ExpectNoPose(const RigProblem& p, const char* what) {
  std::array<Rigid3, 8> poses;
  EXPECT_EQ(SolveGP3P(p.origins, p.directions, p.points, &poses), 0) << what;
}

TEST(GP3PTest, DegenerateCasesGiveNoPose) {
  std::mt19937 rng(8);
  const RigProblem good = MakeRig(rng, {0, 1, 2});
  {
    // Collinear world points: the pose could turn about their line.
    RigProblem p = good;
    p.points[2] = p.points[0] + 2.5 * (p.points[1] - p.points[0]);
    ExpectNoPose(p, "collinear points");
  }
  {
    RigProblem p = good;
    p.points[1] = p.points[0];
    ExpectNoPose(p, "coincident points");
    p.points[2] = p.points[0];
    ExpectNoPose(p, "three coincident points");
  }
  {
    // Parallel rays from collinear origins, and from origins spread out: the depths enter
    // only as differences, so the body can slide along the rays.
    RigProblem p = good;
    for (std::size_t i = 0; i < 3; ++i) {
      p.origins[i] = Eigen::Vector3d(0.2 * static_cast<double>(i), 0, 0);
      p.directions[i] = Eigen::Vector3d(0, 0.6, 0.8);
      p.points[i] =
          p.truth.Inverse() * (p.origins[i] + (2.0 + static_cast<double>(i)) * p.directions[i]);
    }
    ExpectNoPose(p, "parallel rays, collinear origins");
    p.origins[2] = Eigen::Vector3d(0.1, 0.5, -0.3);
    p.points[2] = p.truth.Inverse() * (p.origins[2] + 3.0 * p.directions[2]);
    ExpectNoPose(p, "parallel rays");
  }
  {
    RigProblem p = good;
    p.directions[1] = Eigen::Vector3d::Zero();
    ExpectNoPose(p, "zero direction");
    p = good;
    p.points[2].x() = std::numeric_limits<double>::quiet_NaN();
    ExpectNoPose(p, "NaN point");
    p = good;
    p.origins[0].y() = std::numeric_limits<double>::infinity();
    ExpectNoPose(p, "infinite origin");
  }
}

TEST(GP3PTest, NearDegenerateInputNeverGivesANonFinitePose) {
  // Points and rays close to each degenerate case: whatever comes back is finite and valid.
  std::mt19937 rng(9);
  std::normal_distribution<double> tiny(0, 1);
  for (int trial = 0; trial < 300; ++trial) {
    RigProblem p = MakeRig(rng, {0, 1, 2});
    const double eps = std::pow(10.0, -2 - trial % 12);
    switch (trial % 3) {
      case 0:  // nearly collinear points
        p.points[2] = p.points[0] + 2.0 * (p.points[1] - p.points[0]) + eps * Draw3(rng, tiny);
        break;
      case 1:  // nearly parallel rays
        for (std::size_t i = 1; i < 3; ++i) {
          p.directions[i] = (p.directions[0] + eps * Draw3(rng, tiny)).normalized();
        }
        break;
      default:  // nearly coincident points
        p.points[1] = p.points[0] + eps * Draw3(rng, tiny);
        break;
    }
    std::array<Rigid3, 8> poses;
    const int n = SolveGP3P(p.origins, p.directions, p.points, &poses);
    ASSERT_GE(n, 0);
    ASSERT_LE(n, 8);
    for (int k = 0; k < n; ++k) {
      EXPECT_TRUE(poses[k].rotation.coeffs().allFinite() && poses[k].translation.allFinite());
      EXPECT_NEAR(poses[k].rotation.norm(), 1, 1e-12);
    }
  }
}

TEST(GP3PTest, AllocatesNothing) {
  std::mt19937 rng(10);
  const RigProblem p = MakeRig(rng, {0, 1, 2});
  std::array<Rigid3, 8> poses;
  const testing::ThreadAllocations allocations;
  const int n = SolveGP3P(p.origins, p.directions, p.points, &poses);
  EXPECT_EQ(allocations.count(), 0u);
  EXPECT_GT(n, 0);
}

}  // namespace
}  // namespace sextant
