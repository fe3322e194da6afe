// RANSAC on frames with few inliers against cv::solvePnPRansac (AP3P, 10,000 iterations, 4 px,
// 99.99 %) on the same correspondences, in the same run: 80 correspondences, synthetic, with
// 0 %, 10 % and 50 % of them consistent with the true pose (the rest random image points). The
// first two are frames a tracker must give up on quickly (a wrong prior, a view off the map).
//
//   bench_ransac_bounds [--repeats N] [--json OUT]
#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <functional>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <random>

#include "sextant/core/atomic_file.h"
#include "sextant/localize/absolute_pose.h"

namespace {

using Clock = std::chrono::steady_clock;

double MeanMs(int repeats, const std::function<void(int)>& f) {
  const auto t0 = Clock::now();
  for (int r = 0; r < repeats; ++r) f(r);
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count() / repeats;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("RANSAC on frames with few inliers, against cv::solvePnPRansac");
  int repeats = 20;
  std::string json_path;
  app.add_option("--repeats", repeats, "estimates per case (default 20)");
  app.add_option("--json", json_path, "write the results as JSON");
  CLI11_PARSE(app, argc, argv);

  constexpr int kCount = 80;
  constexpr double kFocal = 525;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uniform(-1, 1);
  nlohmann::json results = nlohmann::json::array();
  fmt::print(
      "| inliers | sextant ms | hypotheses | verdict | solvePnPRansac ms | ratio |\n"
      "|---|---|---|---|---|---|\n");
  for (const double inlier_fraction : {0.0, 0.1, 0.5}) {
    std::vector<Eigen::Vector2d> normalized(kCount);
    std::vector<Eigen::Vector3d> points(kCount);
    std::vector<cv::Point3f> objects(kCount);
    std::vector<cv::Point2f> pixels(kCount);
    for (int i = 0; i < kCount; ++i) {
      const Eigen::Vector3d X(uniform(rng), uniform(rng), 4 + uniform(rng));
      points[i] = X;
      normalized[i] = i < inlier_fraction * kCount
                          ? Eigen::Vector2d(X.x() / X.z(), X.y() / X.z())
                          : Eigen::Vector2d(0.6 * uniform(rng), 0.45 * uniform(rng));
      objects[i] = cv::Point3f(static_cast<float>(X.x()), static_cast<float>(X.y()),
                               static_cast<float>(X.z()));
      pixels[i] = cv::Point2f(static_cast<float>(kFocal * normalized[i].x() + 320),
                              static_cast<float>(kFocal * normalized[i].y() + 240));
    }
    std::vector<sextant::BearingObservation> observations;
    for (const Eigen::Vector2d& n : normalized) {
      observations.push_back(sextant::PinholeObservation(n, kFocal, kFocal));
    }
    sextant::AbsolutePoseEstimator estimator(sextant::PoseEstimationOptions{}, kCount);
    sextant::PoseEstimate estimate;
    const double ours_ms = MeanMs(repeats, [&](int r) {
      estimator.Reseed(static_cast<std::uint64_t>(r) + 1);
      estimator.Estimate(observations, points, &estimate);
    });
    const cv::Mat K = (cv::Mat_<double>(3, 3) << kFocal, 0, 320, 0, kFocal, 240, 0, 0, 1);
    cv::Mat rvec, tvec, inliers;
    const double opencv_ms = MeanMs(repeats, [&](int) {
      cv::solvePnPRansac(objects, pixels, K, cv::noArray(), rvec, tvec, false, 10000, 4.0f, 0.9999,
                         inliers, cv::SOLVEPNP_AP3P);
    });
    const std::string verdict(sextant::PoseVerdictName(estimate.verdict));
    fmt::print("| {:.0f} % of {} | {:.2f} | {} | {} | {:.2f} | {:.1f}x |\n", 100 * inlier_fraction,
               kCount, ours_ms, estimate.iterations, verdict, opencv_ms, opencv_ms / ours_ms);
    results.push_back({{"inlier_fraction", inlier_fraction},
                       {"correspondences", kCount},
                       {"sextant_ms", ours_ms},
                       {"hypotheses", estimate.iterations},
                       {"verdict", verdict},
                       {"opencv_ms", opencv_ms},
                       {"speedup", opencv_ms / ours_ms}});
  }
  if (!json_path.empty()) {
    sextant::WriteFileAtomically(json_path,
                                 [&](std::ostream& out) { out << results.dump(2) << "\n"; });
  }
  return 0;
}
