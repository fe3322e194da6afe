#include "sextant/localize/generalized_pose.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>

#include "sextant/core/error.h"
#include "sextant/testing/alloc_counter.h"
#include "sextant/testing/pose_matchers.h"

namespace sextant {
namespace {

constexpr double kF = 500;

// Three cameras 120 degrees apart, 0.2 m from the body's centre, looking out horizontally
// (camera y down, the body's z up).
std::vector<Rigid3> ThreeCameraRig() {
  std::vector<Rigid3> cam_from_body;
  for (int k = 0; k < 3; ++k) {
    const double angle = 2 * M_PI * k / 3, c = std::cos(angle), s = std::sin(angle);
    Eigen::Matrix3d body_from_cam;
    body_from_cam.col(0) = Eigen::Vector3d(s, -c, 0);
    body_from_cam.col(1) = Eigen::Vector3d(0, 0, -1);
    body_from_cam.col(2) = Eigen::Vector3d(c, s, 0);
    const Rigid3 pose{Eigen::Quaterniond(body_from_cam), 0.2 * Eigen::Vector3d(c, s, 0)};
    cam_from_body.push_back(pose.Inverse());
  }
  return cam_from_body;
}

// Two cameras looking ahead, 12 cm apart.
std::vector<Rigid3> StereoPair() {
  return {Rigid3{Eigen::Quaterniond::Identity(), {0.06, 0, 0}},
          Rigid3{Eigen::Quaterniond::Identity(), {-0.06, 0, 0}}};
}

struct RigFrame {
  Rigid3 truth;  // body_from_world
  std::vector<BearingObservation> observations;
  std::vector<std::uint8_t> cameras;
  std::vector<Eigen::Vector3d> points;
};

// Per camera, `per_camera[c]` points 2-8 m in front of it within a 640x480 image of focal 500,
// the first `outliers[c]` of them paired with random image points, the others with Gaussian
// noise of noise_px. The draws are sequenced one by one (an argument list's order of
// evaluation is unspecified, and the frame must be the same on every architecture).
RigFrame MakeFrame(const std::vector<Rigid3>& cam_from_body, const std::vector<int>& per_camera,
                   const std::vector<int>& outliers, double noise_px, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1), depth(2, 8);
  std::normal_distribution<double> noise(0, noise_px / kF), gauss(0, 1);
  RigFrame f;
  const double ax = 0.3 * gauss(rng), ay = 0.3 * gauss(rng), az = 0.3 * gauss(rng);
  const double tx = gauss(rng), ty = gauss(rng), tz = gauss(rng);
  f.truth = {Eigen::Quaterniond(1, ax, ay, az).normalized(), {tx, ty, tz}};
  const Rigid3 world_from_body = f.truth.Inverse();
  for (std::size_t c = 0; c < per_camera.size(); ++c) {
    const Rigid3 body_from_cam = cam_from_body[c].Inverse();
    for (int i = 0; i < per_camera[c]; ++i) {
      const double z = depth(rng), x = 0.64 * u(rng), y = 0.48 * u(rng);
      const Eigen::Vector3d in_cam(x * z, y * z, z);
      f.points.push_back(world_from_body * (body_from_cam * in_cam));
      Eigen::Vector2d normalized;
      if (i < outliers[c]) {
        const double ox = 0.64 * u(rng), oy = 0.48 * u(rng);
        normalized = {ox, oy};
      } else {
        const double nx = noise(rng), ny = noise(rng);
        normalized = {x + nx, y + ny};
      }
      f.observations.push_back(PinholeObservation(normalized, kF, kF));
      f.cameras.push_back(static_cast<std::uint8_t>(c));
    }
  }
  return f;
}

// [rotation as the left perturbation, translation difference]: the covariance's parameters.
Eigen::Matrix<double, 6, 1> PoseError(const Rigid3& estimate, const Rigid3& truth) {
  Eigen::Matrix<double, 6, 1> error;
  const Eigen::AngleAxisd turn(estimate.rotation * truth.rotation.inverse());
  error << turn.angle() * turn.axis(), estimate.translation - truth.translation;
  return error;
}

double CentreError(const Rigid3& estimate, const Rigid3& truth) {
  return (estimate.Centre() - truth.Centre()).norm();
}

TEST(GeneralizedPoseTest, NoiseFreeRigRecoversThePoseTo1e6) {
  const auto rig = ThreeCameraRig();
  const RigFrame f = MakeFrame(rig, {100, 100, 100}, {50, 50, 50}, 0, 1);
  GeneralizedPoseEstimator estimator({}, rig, 300);
  GeneralizedPoseEstimate e;
  std::vector<std::uint8_t> inliers;
  ASSERT_TRUE(estimator.Estimate(f.observations, f.cameras, f.points, &e, &inliers));
  EXPECT_THAT(e.body_from_world, testing::IsNearPose(f.truth, 1e-6, 1e-6));
  EXPECT_EQ(e.verdict, PoseVerdict::kOk);
  EXPECT_NEAR(e.num_inliers, 150, 3);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(e.camera_inliers[c], 50, 2);
  EXPECT_EQ(e.camera_inliers[3], 0);
}

class RigWithOutliers : public ::testing::TestWithParam<int> {};

TEST_P(RigWithOutliers, HalfOutliersAndHalfAPixelOfNoise) {
  const auto rig = GetParam() == 3 ? ThreeCameraRig() : StereoPair();
  const std::vector<int> per_camera(rig.size(), 100), outliers(rig.size(), 50);
  const RigFrame f = MakeFrame(rig, per_camera, outliers, 0.5, 2);
  GeneralizedPoseEstimator estimator({}, rig, f.points.size());
  GeneralizedPoseEstimate e;
  ASSERT_TRUE(estimator.Estimate(f.observations, f.cameras, f.points, &e));
  EXPECT_THAT(e.body_from_world, testing::IsNearPose(f.truth, 2e-3, 1e-2));
  EXPECT_LT(CentreError(e.body_from_world, f.truth), 1e-2);
  EXPECT_EQ(e.verdict, PoseVerdict::kOk);
  EXPECT_NEAR(e.rms_error_px, 0.5 * std::sqrt(2.0), 0.15);  // two axes of 0.5 px noise
  for (std::size_t c = 0; c < rig.size(); ++c) EXPECT_NEAR(e.camera_inliers[c], 50, 3);
}

INSTANTIATE_TEST_SUITE_P(ThreeCamerasAndStereo, RigWithOutliers, ::testing::Values(3, 2));

TEST(GeneralizedPoseTest, ACameraWithOnlyOutliersOrNoMatchesLeavesThePoseToTheOthers) {
  const auto rig = ThreeCameraRig();
  GeneralizedPoseEstimator estimator({}, rig, 300);
  GeneralizedPoseEstimate e;
  const RigFrame blind = MakeFrame(rig, {80, 80, 80}, {40, 40, 80}, 0.5, 3);
  ASSERT_TRUE(estimator.Estimate(blind.observations, blind.cameras, blind.points, &e));
  EXPECT_THAT(e.body_from_world, testing::IsNearPose(blind.truth, 3e-3, 2e-2));
  EXPECT_LE(e.camera_inliers[2], 2);  // a random match may land near its point
  EXPECT_GE(std::min(e.camera_inliers[0], e.camera_inliers[1]), 37);
  const RigFrame absent = MakeFrame(rig, {80, 80, 0}, {40, 40, 0}, 0.5, 4);
  ASSERT_TRUE(estimator.Estimate(absent.observations, absent.cameras, absent.points, &e));
  EXPECT_THAT(e.body_from_world, testing::IsNearPose(absent.truth, 3e-3, 2e-2));
  EXPECT_EQ(e.camera_inliers[2], 0);
}

TEST(GeneralizedPoseTest, CovarianceMatchesTheErrorOverRepeatedNoise) {
  // The error's squared Mahalanobis distance under the estimated covariance averages the
  // number of parameters, 6, when the covariance is right.
  const auto rig = ThreeCameraRig();
  GeneralizedPoseEstimator estimator({}, rig, 150);
  constexpr int kDraws = 100;
  double sum = 0;
  for (unsigned seed = 0; seed < kDraws; ++seed) {
    const RigFrame f = MakeFrame(rig, {50, 50, 50}, {10, 10, 10}, 0.5, 100 + seed);
    GeneralizedPoseEstimate e;
    ASSERT_TRUE(estimator.Estimate(f.observations, f.cameras, f.points, &e));
    const Eigen::Matrix<double, 6, 1> error = PoseError(e.body_from_world, f.truth);
    sum += error.dot(e.covariance.ldlt().solve(error));
  }
  const double mean = sum / kDraws;
  std::printf("mean squared Mahalanobis distance over %d draws: %.2f\n", kDraws, mean);
  EXPECT_GT(mean, 4.0);
  EXPECT_LT(mean, 8.5);
}

// The median of `values` (infinite entries count as the largest).
double Median(std::vector<double> values) {
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  return values[values.size() / 2];
}

TEST(GeneralizedPoseTest, BeatsTheBestSingleCameraWhenEachHasFewNoisyMatches) {
  // 12 matches per camera, 2 of them outliers, 1 px of noise: each camera alone has a weak,
  // short-baseline view; the rig sees all around. A lost single-camera pose counts as an
  // infinite error.
  const auto rig = ThreeCameraRig();
  PoseEstimationOptions options;
  options.min_inliers_weak = 6;
  options.min_inliers_ok = 6;
  GeneralizedPoseEstimator rig_estimator(options, rig, 36);
  AbsolutePoseEstimator camera_estimator(options, 12);
  constexpr int kTrials = 100;
  constexpr double kLost = std::numeric_limits<double>::infinity();
  std::vector<double> rig_rotation, rig_centre;
  std::array<std::vector<double>, 3> camera_rotation, camera_centre;
  for (unsigned trial = 0; trial < kTrials; ++trial) {
    const RigFrame f = MakeFrame(rig, {12, 12, 12}, {2, 2, 2}, 1.0, 1000 + trial);
    GeneralizedPoseEstimate e;
    const bool found = rig_estimator.Estimate(f.observations, f.cameras, f.points, &e);
    rig_rotation.push_back(found ? testing::RotationDistance(e.body_from_world, f.truth) : kLost);
    rig_centre.push_back(found ? CentreError(e.body_from_world, f.truth) : kLost);
    for (std::size_t c = 0; c < 3; ++c) {
      const std::span<const BearingObservation> x(f.observations.data() + 12 * c, 12);
      const std::span<const Eigen::Vector3d> X(f.points.data() + 12 * c, 12);
      PoseEstimate single;
      const bool ok = camera_estimator.Estimate(x, X, &single);
      const Rigid3 body_from_world = rig[c].Inverse() * single.cam_from_world;
      camera_rotation[c].push_back(ok ? testing::RotationDistance(body_from_world, f.truth)
                                      : kLost);
      camera_centre[c].push_back(ok ? CentreError(body_from_world, f.truth) : kLost);
    }
  }
  double best_rotation = kLost, best_centre = kLost;
  for (std::size_t c = 0; c < 3; ++c) {
    best_rotation = std::min(best_rotation, Median(camera_rotation[c]));
    best_centre = std::min(best_centre, Median(camera_centre[c]));
  }
  const double rotation = Median(rig_rotation), centre = Median(rig_centre);
  std::printf("median rotation error: rig %.3g deg, best single camera %.3g deg\n",
              rotation * 180 / M_PI, best_rotation * 180 / M_PI);
  std::printf("median centre error: rig %.3g m, best single camera %.3g m\n", centre, best_centre);
  EXPECT_LT(rotation, 0.5 * best_rotation);
  EXPECT_LT(centre, 0.5 * best_centre);
}

TEST(GeneralizedPoseTest, SteadyStateAllocatesNothing) {
  const auto rig = ThreeCameraRig();
  GeneralizedPoseEstimator estimator({}, rig, 300);
  const RigFrame f = MakeFrame(rig, {100, 100, 100}, {50, 50, 50}, 0.5, 5);
  GeneralizedPoseEstimate e;
  std::vector<std::uint8_t> inliers;
  ASSERT_TRUE(estimator.Estimate(f.observations, f.cameras, f.points, &e, &inliers));
  const testing::ThreadAllocations allocations;
  for (int round = 0; round < 3; ++round) {
    estimator.Estimate(f.observations, f.cameras, f.points, &e, &inliers);
  }
  EXPECT_EQ(allocations.count(), 0u);
  EXPECT_EQ(e.verdict, PoseVerdict::kOk);
}

TEST(GeneralizedPoseTest, TheSameSeedGivesTheSamePose) {
  const auto rig = StereoPair();
  const RigFrame f = MakeFrame(rig, {60, 60}, {30, 30}, 1.0, 6);
  GeneralizedPoseEstimator a({}, rig, 120), b({}, rig, 120);
  GeneralizedPoseEstimate ea, eb;
  ASSERT_TRUE(a.Estimate(f.observations, f.cameras, f.points, &ea));
  ASSERT_TRUE(b.Estimate(f.observations, f.cameras, f.points, &eb));
  EXPECT_EQ(ea.body_from_world.rotation.coeffs(), eb.body_from_world.rotation.coeffs());
  EXPECT_EQ(ea.body_from_world.translation, eb.body_from_world.translation);
  EXPECT_EQ(ea.iterations, eb.iterations);
  a.Reseed(PoseEstimationOptions{}.seed);
  ASSERT_TRUE(a.Estimate(f.observations, f.cameras, f.points, &eb));
  EXPECT_EQ(ea.body_from_world.translation, eb.body_from_world.translation);
}

TEST(GeneralizedPoseTest, BadInputIsLostNotAnError) {
  const auto rig = StereoPair();
  const RigFrame f = MakeFrame(rig, {20, 20}, {0, 0}, 0, 7);
  GeneralizedPoseEstimator estimator({}, rig, 40);
  GeneralizedPoseEstimate e;
  std::vector<std::uint8_t> cameras = f.cameras;
  cameras[5] = 2;  // no such camera
  EXPECT_FALSE(estimator.Estimate(f.observations, cameras, f.points, &e));
  EXPECT_EQ(e.verdict, PoseVerdict::kLost);
  cameras.pop_back();
  EXPECT_FALSE(estimator.Estimate(f.observations, cameras, f.points, &e));
  const std::span<const BearingObservation> three(f.observations.data(), 3);
  EXPECT_FALSE(
      estimator.Estimate(three, std::span(f.cameras).first(3), std::span(f.points).first(3), &e));
  EXPECT_THROW(GeneralizedPoseEstimator({}, {}, 10), InputError);
  EXPECT_THROW(GeneralizedPoseEstimator({}, std::vector<Rigid3>(9), 10), InputError);
}

TEST(GeneralizedPoseTest, RefineConvergesFromAPerturbedPose) {
  const auto rig = ThreeCameraRig();
  const RigFrame f = MakeFrame(rig, {30, 30, 30}, {0, 0, 0}, 0, 8);
  GeneralizedPoseEstimator estimator({}, rig, 90);
  Rigid3 start = f.truth;
  start.rotation =
      (Eigen::Quaterniond(Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitY())) * start.rotation)
          .normalized();
  start.translation += Eigen::Vector3d(0.05, -0.03, 0.1);
  const Rigid3 refined = estimator.Refine(f.observations, f.cameras, f.points, start, 1.0);
  EXPECT_THAT(refined, testing::IsNearPose(f.truth, 1e-9, 1e-9));
}

}  // namespace
}  // namespace sextant
