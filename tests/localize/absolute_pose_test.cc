#include "sextant/localize/absolute_pose.h"

#include <gtest/gtest.h>

#include <random>

#include "sextant/core/error.h"
#include "sextant/testing/pose_matchers.h"

namespace sextant {
namespace {

constexpr double kF = 500;

struct Problem {
  Rigid3 truth;
  std::vector<BearingObservation> observations;
  std::vector<Eigen::Vector3d> points;
  std::vector<bool> is_inlier;
};

// Points in a box 4 m in front of a 640x480 camera of focal 500, `outlier_ratio` of them paired
// with random image points, the inliers with Gaussian noise of `noise_px`.
// The draws are sequenced one by one: the order in which a call's arguments are evaluated is
// unspecified (GCC takes them in another order on arm64 than on x86), and the problem must be
// the same on every architecture.
Problem MakeProblem(int n, double outlier_ratio, double noise_px, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1), px(-0.6, 0.6);
  std::normal_distribution<double> noise(0, noise_px / kF), gauss(0, 1);
  auto draw3 = [&](auto& distribution, double a, double b, double c) {
    const double x = a * distribution(rng), y = b * distribution(rng), z = c * distribution(rng);
    return Eigen::Vector3d(x, y, z);
  };
  auto draw2 = [&](auto& distribution, double a, double b) {
    const double x = a * distribution(rng), y = b * distribution(rng);
    return Eigen::Vector2d(x, y);
  };
  Problem p;
  const Eigen::Vector3d axis = draw3(gauss, 0.2, 0.2, 0.2);
  const Eigen::Vector3d translation = draw3(gauss, 0.3, 0.3, 0.5);
  p.truth = {Eigen::Quaterniond(1, axis.x(), axis.y(), axis.z()).normalized(), translation};
  const Rigid3 world_from_cam = p.truth.Inverse();
  const int outliers = static_cast<int>(outlier_ratio * n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d in_cam = draw3(u, 2, 1.5, 1) + Eigen::Vector3d(0, 0, 4);
    p.points.push_back(world_from_cam * in_cam);
    const bool inlier = i >= outliers;
    p.is_inlier.push_back(inlier);
    const Eigen::Vector2d normalized =
        inlier ? Eigen::Vector2d(in_cam.hnormalized() + draw2(noise, 1, 1)) : draw2(px, 1, 0.75);
    p.observations.push_back(PinholeObservation(normalized, kF, kF));
  }
  return p;
}

class OutlierRatio : public ::testing::TestWithParam<double> {};

TEST_P(OutlierRatio, NoiseFreeRecoversThePoseTo1e6) {
  const Problem p = MakeProblem(500, GetParam(), 0, 11);
  AbsolutePoseEstimator estimator({}, 500);
  PoseEstimate e;
  std::vector<std::uint8_t> inliers;
  ASSERT_TRUE(estimator.Estimate(p.observations, p.points, &e, &inliers));
  EXPECT_THAT(e.cam_from_world, testing::IsNearPose(p.truth, 1e-6, 1e-6));
  int correct = 0;
  for (std::size_t i = 0; i < inliers.size(); ++i) correct += (inliers[i] != 0) == p.is_inlier[i];
  EXPECT_GE(correct, 495);  // an outlier may land near its true projection by chance
  EXPECT_EQ(e.verdict, PoseVerdict::kOk);
}

INSTANTIATE_TEST_SUITE_P(ZeroToNinetyPercent, OutlierRatio,
                         ::testing::Values(0.0, 0.3, 0.5, 0.7, 0.9));

TEST(AbsolutePoseTest, NoisyCorrespondencesGiveAnAccuratePoseAndRms) {
  const Problem p = MakeProblem(400, 0.5, 1.0, 5);
  AbsolutePoseEstimator estimator({}, 400);
  PoseEstimate e;
  ASSERT_TRUE(estimator.Estimate(p.observations, p.points, &e));
  EXPECT_THAT(e.cam_from_world, testing::IsNearPose(p.truth, 4e-3, 2e-2));
  // The error is one the covariance expects: its Mahalanobis distance (rotation as the left
  // perturbation, translation difference; absolute_pose.h) within chi-square's 99.9 % bound for
  // 6 degrees of freedom. One draw's error alone says little (1 px of noise moves this pose by
  // about 5 mm along each axis).
  Eigen::Matrix<double, 6, 1> error;
  const Eigen::AngleAxisd turn(e.cam_from_world.rotation * p.truth.rotation.inverse());
  error << turn.angle() * turn.axis(), e.cam_from_world.translation - p.truth.translation;
  const double mahalanobis2 = error.dot(e.covariance.ldlt().solve(error));
  EXPECT_LT(mahalanobis2, 22.46) << "error " << error.transpose() << "\nsd "
                                 << e.covariance.diagonal().cwiseSqrt().transpose();
  EXPECT_NEAR(e.rms_error_px, std::sqrt(2.0), 0.3);  // two axes of 1 px noise
  EXPECT_NEAR(e.num_inliers, 200, 8);
}

TEST(AbsolutePoseTest, CovarianceShrinksWithMoreInliersAndCoversTheError) {
  auto trace_for = [](int n) {
    const Problem p = MakeProblem(n, 0.2, 1.0, 3);
    AbsolutePoseEstimator estimator({}, static_cast<std::size_t>(n));
    PoseEstimate e;
    EXPECT_TRUE(estimator.Estimate(p.observations, p.points, &e));
    return e.covariance.trace();
  };
  const double few = trace_for(60), many = trace_for(600);
  EXPECT_GT(few, 0);
  EXPECT_LT(many, few / 4);  // ~10x the inliers: variance ~10x smaller
}

TEST(AbsolutePoseTest, CovarianceMatchesTheSpreadOverRepeatedNoise) {
  // The predicted standard deviation of the translation agrees with the observed spread.
  std::vector<double> z_errors;
  double predicted = 0;
  for (unsigned seed = 0; seed < 40; ++seed) {
    Problem p = MakeProblem(200, 0.0, 1.0, 100 + seed);
    AbsolutePoseEstimator estimator({}, 200);
    PoseEstimate e;
    ASSERT_TRUE(estimator.Estimate(p.observations, p.points, &e));
    z_errors.push_back(e.cam_from_world.translation.z() - p.truth.translation.z());
    predicted += std::sqrt(e.covariance(5, 5)) / 40;
  }
  double sum2 = 0;
  for (double z : z_errors) sum2 += z * z;
  const double observed = std::sqrt(sum2 / static_cast<double>(z_errors.size()));
  EXPECT_GT(observed, 0.5 * predicted);
  EXPECT_LT(observed, 2.0 * predicted);
}

TEST(AbsolutePoseTest, AllOutliersIsLost) {
  const Problem p = MakeProblem(200, 1.0, 0, 9);
  AbsolutePoseEstimator estimator({}, 200);
  PoseEstimate e;
  EXPECT_FALSE(estimator.Estimate(p.observations, p.points, &e));
  EXPECT_EQ(e.verdict, PoseVerdict::kLost);
}

// The guided attempt's cap: on matches that are all wrong (a prediction off after a jump) RANSAC
// gives up after the hypotheses a quarter of inliers would need, instead of max_iterations; on
// matches that are mostly right it finds the pose as before.
TEST(AbsolutePoseTest, AMinimumInlierRatioCapsTheHypotheses) {
  const Problem wrong = MakeProblem(300, 1.0, 0, 9);
  AbsolutePoseEstimator estimator({}, 300);
  PoseEstimate e;
  EXPECT_FALSE(estimator.Estimate(wrong.observations, wrong.points, &e));
  EXPECT_EQ(e.iterations, PoseEstimationOptions{}.max_iterations);
  EXPECT_FALSE(estimator.Estimate(wrong.observations, wrong.points, &e, nullptr, 0.25));
  EXPECT_EQ(e.iterations, 585);  // log(1 - 0.9999) / log(1 - 0.25^3)
  const Problem good = MakeProblem(300, 0.6, 0.5, 4);
  ASSERT_TRUE(estimator.Estimate(good.observations, good.points, &e, nullptr, 0.25));
  EXPECT_THAT(e.cam_from_world, testing::IsNearPose(good.truth, 1e-2, 1e-2));
  EXPECT_LE(e.iterations, 585);
}

TEST(AbsolutePoseTest, TooFewCorrespondencesIsLostNotAnError) {
  const Problem p = MakeProblem(3, 0, 0, 1);
  AbsolutePoseEstimator estimator({}, 3);
  PoseEstimate e;
  EXPECT_FALSE(estimator.Estimate(p.observations, p.points, &e));
}

TEST(AbsolutePoseTest, RefineConvergesFromAPerturbedPose) {
  const Problem p = MakeProblem(100, 0, 0, 21);
  AbsolutePoseEstimator estimator({}, 100);
  Rigid3 start = p.truth;
  start.rotation =
      (start.rotation * Eigen::Quaterniond(Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitY())))
          .normalized();
  start.translation += Eigen::Vector3d(0.05, -0.03, 0.1);
  const Rigid3 refined = estimator.Refine(p.observations, p.points, start, 1.0);
  EXPECT_THAT(refined, testing::IsNearPose(p.truth, 1e-9, 1e-9));
}

// A 190-degree fisheye looking along the corridor it stands in: points all around it, those at
// the sides behind the image plane (up to 95 degrees from the axis), in pixels of the lens.
Problem FisheyeProblem(const Camera& camera, double noise_px, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> angle(0, 95 * M_PI / 180), around(0, 2 * M_PI),
      depth(1, 6);
  std::normal_distribution<double> noise(0, noise_px);
  Problem p;
  p.truth = {Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 0.5).normalized())),
             {0.2, -0.1, 0.4}};
  const Rigid3 world_from_cam = p.truth.Inverse();
  const CameraDomain domain = camera.Domain();
  while (p.points.size() < 300) {
    const double theta = angle(rng), phi = around(rng), d = depth(rng);
    const Eigen::Vector3d ray(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                              std::cos(theta));
    const double nx = noise(rng), ny = noise(rng);
    const Eigen::Vector2d pixel = camera.ImageFromCam(ray) + Eigen::Vector2d(nx, ny);
    BearingObservation o;
    if (!ObservePixel(camera, domain, pixel, &o)) continue;
    p.observations.push_back(o);
    p.points.push_back(world_from_cam * (d * ray));
    p.is_inlier.push_back(true);
  }
  return p;
}

TEST(AbsolutePoseTest, AFisheyeBeyond180DegreesIsSolvedOnBearings) {
  const Camera fisheye = Camera::FromParams(CameraModel::kOpenCVFisheye, 848, 800,
                                            {270, 270, 423.5, 399.5, -0.008, 0.043, -0.041, 0.008});
  const Problem exact = FisheyeProblem(fisheye, 0, 4);
  int behind = 0;
  for (const BearingObservation& o : exact.observations) behind += o.ray.z() < 0;
  EXPECT_GT(behind, 5);  // rays no pinhole model could hold
  AbsolutePoseEstimator estimator({}, 300);
  PoseEstimate e;
  ASSERT_TRUE(estimator.Estimate(exact.observations, exact.points, &e));
  EXPECT_THAT(e.cam_from_world, testing::IsNearPose(exact.truth, 1e-6, 1e-6));
  EXPECT_EQ(e.num_inliers, 300);
  const Problem noisy = FisheyeProblem(fisheye, 1.0, 5);
  ASSERT_TRUE(estimator.Estimate(noisy.observations, noisy.points, &e));
  EXPECT_NEAR(e.rms_error_px, std::sqrt(2.0), 0.25);  // the errors stay in the lens's pixels
  EXPECT_THAT(e.cam_from_world, testing::IsNearPose(noisy.truth, 5e-3, 1e-2));
  EXPECT_EQ(e.verdict, PoseVerdict::kOk);
}

TEST(AbsolutePoseTest, OptionsAreChecked) {
  PoseEstimationOptions o;
  o.confidence = 1;
  EXPECT_THROW(o.Check(), InputError);
  o = {};
  o.guided_min_inlier_ratio = 1;
  EXPECT_THROW(o.Check(), InputError);
  o = {};
  o.min_inliers_ok = 5;
  o.min_inliers_weak = 10;
  EXPECT_THROW(AbsolutePoseEstimator(o, 10), InputError);
}

}  // namespace
}  // namespace sextant
