// Per-frame time of each localization step against OpenCV's baseline in the same run:
// SIFT extraction, 2-NN matching with the ratio test (Sextant's matcher vs
// cv::FlannBasedMatcher), and pose (Sextant's LO-RANSAC + refinement vs cv::solvePnPRansac AP3P
// + solvePnPRefineLM) on the same correspondences, with each pose's error against the truth.
//
//   bench_localize_steps [--data DIR] [--repeats N] [--json OUT]
//
// Frames: a fountain query centre-cropped to 4:3 and resized to 640x480 against the
// quarter-resolution map, and cropped to 16:9 and resized to 1280x720 against the full-resolution
// map (both maps from the training split with the builder's defaults).
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "bench_data.h"
#include "sextant/core/atomic_file.h"
#include "sextant/evaluation/pose_error.h"
#include "sextant/evaluation/pose_list.h"
#include "sextant/image/gray_decoder.h"
#include "sextant/localize/localizer.h"
#include "sextant/map_builder/builder.h"
#include "sextant/sfm/colmap.h"
#include "sextant/sfm/normals.h"

namespace sextant {
namespace {

using Clock = std::chrono::steady_clock;

template <typename F>
double MedianMs(int repeats, F&& f) {
  std::vector<double> ms;
  f();  // warm-up
  for (int i = 0; i < repeats; ++i) {
    const auto t0 = Clock::now();
    f();
    ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  return ms[ms.size() / 2];
}

struct Frame {
  cv::Mat gray;
  Camera camera;
  Rigid3 truth;
};

// Centre-crops the image to the aspect of width x height and resizes it; the camera follows.
Frame MakeFrame(const std::filesystem::path& image, const PosedCamera& truth, int width,
                int height) {
  const cv::Mat full = ReadGrayImage(image);
  const double aspect = static_cast<double>(width) / height;
  int crop_w = full.cols, crop_h = static_cast<int>(std::lround(full.cols / aspect));
  if (crop_h > full.rows)
    crop_h = full.rows, crop_w = static_cast<int>(std::lround(full.rows * aspect));
  const int x0 = (full.cols - crop_w) / 2, y0 = (full.rows - crop_h) / 2;
  Frame f;
  cv::resize(full(cv::Rect(x0, y0, crop_w, crop_h)), f.gray, {width, height}, 0, 0, cv::INTER_AREA);
  const double s = static_cast<double>(width) / crop_w;
  f.camera = {CameraModel::kPinhole,
              width,
              height,
              truth.camera.fx * s,
              truth.camera.fy * s,
              (truth.camera.cx - x0 + 0.5) * s - 0.5,
              (truth.camera.cy - y0 + 0.5) * s - 0.5};
  f.truth = truth.cam_from_world;
  return f;
}

std::shared_ptr<const KeypointMap> BuildMap(const std::filesystem::path& scene) {
  Reconstruction rec = ReadColmap(scene / "colmap" / "train_split" / "sparse_bin");
  EstimateNormals({}, &rec);
  MapBuilderOptions o;
  o.show_progress = false;
  return std::make_shared<const KeypointMap>(BuildKeypointMap(rec, scene / "images", o, {}).map);
}

nlohmann::json RunFrame(const std::string& label, const KeypointMap& map_ref,
                        std::shared_ptr<const KeypointMap> map, const Frame& frame, int repeats) {
  // Extraction: Sextant's extractor is OpenCV's SIFT for now (ratio 1 by construction).
  auto extractor = CreateFeatureExtractor({});
  Features features;
  const double sextant_sift = MedianMs(repeats, [&] { extractor->Extract(frame.gray, &features); });
  auto cv_sift = cv::SIFT::create();
  std::vector<cv::KeyPoint> cv_keypoints;
  cv::Mat cv_descriptors;
  const double opencv_sift = MedianMs(repeats, [&] {
    cv_keypoints.clear();
    cv_sift->detectAndCompute(frame.gray, cv::noArray(), cv_keypoints, cv_descriptors);
  });

  // Matching.
  DescriptorMatcher matcher(map_ref, {});
  std::vector<Match2D3D> matches, guided;
  const double sextant_match = MedianMs(repeats, [&] { matcher.Match(features, &matches); });
  // Guided by the true pose nudged by 0.3 degrees, as a prediction from the last frame would be.
  Rigid3 predicted = frame.truth;
  predicted.rotation =
      (Eigen::Quaterniond(Eigen::AngleAxisd(0.3 * M_PI / 180, Eigen::Vector3d::UnitY())) *
       predicted.rotation)
          .normalized();
  const double sextant_guided =
      MedianMs(repeats, [&] { matcher.MatchGuided(features, frame.camera, predicted, &guided); });
  cv::Mat train(static_cast<int>(map_ref.num_descriptors()), kDescriptorSize, CV_8U,
                const_cast<std::uint8_t*>(map_ref.descriptors.data()));
  cv::Mat train_f, query_f;
  train.convertTo(train_f, CV_32F);
  cv::Mat(static_cast<int>(features.size()), kDescriptorSize, CV_8U,
          const_cast<std::uint8_t*>(features.descriptors.data()))
      .convertTo(query_f, CV_32F);
  cv::FlannBasedMatcher flann;
  flann.add(train_f);
  flann.train();
  std::vector<cv::DMatch> cv_matches;
  const double opencv_match = MedianMs(repeats, [&] {
    std::vector<std::vector<cv::DMatch>> knn;
    flann.knnMatch(query_f, knn, 2);
    cv_matches.clear();
    for (const auto& m : knn) {
      if (m.size() == 2 && m[0].distance < 0.8f * m[1].distance) cv_matches.push_back(m[0]);
    }
  });

  // Pose on the same correspondences (Sextant's matches).
  std::vector<BearingObservation> observations;
  std::vector<Eigen::Vector3d> points;
  std::vector<cv::Point2d> pixels;
  std::vector<cv::Point3d> objects;
  const CameraDomain domain = frame.camera.Domain();
  for (const Match2D3D& m : matches) {
    const Keypoint& k = features.keypoints[m.query];
    BearingObservation o;
    if (!ObservePixel(frame.camera, domain, {k.x, k.y}, &o)) continue;
    observations.push_back(o);
    const Eigen::Vector3d& X = map_ref.positions[m.keypoint];
    points.push_back(X);
    pixels.emplace_back(k.x, k.y);
    objects.emplace_back(X.x(), X.y(), X.z());
  }
  AbsolutePoseEstimator estimator({}, observations.size());
  PoseEstimate estimate;
  const double sextant_pose =
      MedianMs(repeats, [&] { estimator.Estimate(observations, points, &estimate); });
  const cv::Matx33d K(frame.camera.fx, 0, frame.camera.cx, 0, frame.camera.fy, frame.camera.cy, 0,
                      0, 1);
  cv::Mat rvec, tvec;
  std::vector<int> inliers;
  const double opencv_pose = MedianMs(repeats, [&] {
    rvec.release();
    tvec.release();
    cv::solvePnPRansac(objects, pixels, K, cv::noArray(), rvec, tvec, false, 10000, 4.0f, 0.9999,
                       inliers, cv::SOLVEPNP_AP3P);
    std::vector<cv::Point3d> in_obj;
    std::vector<cv::Point2d> in_px;
    for (int i : inliers) {
      in_obj.push_back(objects[static_cast<std::size_t>(i)]);
      in_px.push_back(pixels[static_cast<std::size_t>(i)]);
    }
    if (in_obj.size() >= 4) cv::solvePnPRefineLM(in_obj, in_px, K, cv::noArray(), rvec, tvec);
  });
  cv::Matx33d R;
  cv::Rodrigues(rvec, R);
  Eigen::Matrix3d Re;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) Re(i, j) = R(i, j);
  const Rigid3 cv_pose{Eigen::Quaterniond(Re),
                       {tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)}};
  const PoseError ours = ComparePoses(estimate.cam_from_world, frame.truth);
  const PoseError theirs = ComparePoses(cv_pose, frame.truth);

  // The whole Localizer (extraction + matching + pose) as the daemon runs it.
  Localizer localizer(map, {});
  const double sextant_total =
      MedianMs(repeats, [&] { localizer.Localize(frame.gray, frame.camera); });

  fmt::print("\n### {} ({} map keypoints, {} query keypoints, {} matches, matcher: {})\n\n", label,
             map_ref.size(), features.size(), matches.size(),
             matcher.UsesKdTree(features.size()) ? "KD-tree" : "exact");
  fmt::print("| step | Sextant ms | OpenCV ms | OpenCV / Sextant |\n|---|---|---|---|\n");
  auto row = [](const char* step, double ours_ms, double theirs_ms) {
    fmt::print("| {} | {:.2f} | {:.2f} | {:.2f} |\n", step, ours_ms, theirs_ms,
               theirs_ms / ours_ms);
  };
  row("SIFT extraction", sextant_sift, opencv_sift);
  row("2-NN matching + ratio", sextant_match, opencv_match);
  row("guided matching (vs OpenCV global)", sextant_guided, opencv_match);
  row("RANSAC + refinement", sextant_pose, opencv_pose);
  row("whole frame", sextant_total, opencv_sift + opencv_match + opencv_pose);
  fmt::print(
      "\npose on the same {} matches: Sextant {} inliers, {:.4f} deg, {:.4f} %; OpenCV {} "
      "inliers, {:.4f} deg, {:.4f} %\n",
      matches.size(), estimate.num_inliers, ours.rotation_deg, 100 * ours.translation_relative,
      inliers.size(), theirs.rotation_deg, 100 * theirs.translation_relative);
  return {
      {"frame", label},
      {"map_keypoints", map_ref.size()},
      {"query_keypoints", features.size()},
      {"matches", matches.size()},
      {"ms",
       {{"sextant",
         {{"sift", sextant_sift},
          {"matching", sextant_match},
          {"guided_matching", sextant_guided},
          {"pose", sextant_pose},
          {"total", sextant_total}}},
        {"opencv", {{"sift", opencv_sift}, {"matching", opencv_match}, {"pose", opencv_pose}}}}},
      {"pose_error",
       {{"sextant_rotation_deg", ours.rotation_deg},
        {"sextant_translation_percent", 100 * ours.translation_relative},
        {"opencv_rotation_deg", theirs.rotation_deg},
        {"opencv_translation_percent", 100 * theirs.translation_relative}}}};
}

}  // namespace
}  // namespace sextant

int main(int argc, char** argv) {
  using namespace sextant;
  CLI::App app("The localizer's steps (matching, RANSAC, refinement) against OpenCV's");
  std::filesystem::path data;
  int repeats = 11;
  std::string json_out;
  bench::AddDataOption(app, &data);
  app.add_option("--repeats", repeats, "timed runs per step (default 11)")
      ->check(CLI::Range(1, 1000000));
  app.add_option("--json", json_out, "write the results as JSON");
  CLI11_PARSE(app, argc, argv);
  return bench::RunOrReport([&] {
    cv::setNumThreads(1);  // one core each, as in shared/notes/sift-baseline.md
    nlohmann::json all = nlohmann::json::array();
    const auto quarter = data / "strecha_fountain_P11_quarter";
    const auto full = data / "strecha_fountain_P11";
    const auto q_cams = ReadPosedCameras(quarter / "cameras_w2c.txt");
    const auto f_cams = ReadPosedCameras(full / "cameras_w2c.txt");
    {
      const auto map = BuildMap(quarter);
      const Frame frame = MakeFrame(quarter / "images" / q_cams[6].name, q_cams[6], 640, 480);
      all.push_back(RunFrame("640x480 (fountain 0006, quarter map)", *map, map, frame, repeats));
    }
    {
      const auto map = BuildMap(full);
      const Frame frame = MakeFrame(full / "images" / f_cams[6].name, f_cams[6], 1280, 720);
      all.push_back(RunFrame("1280x720 (fountain 0006, full map)", *map, map, frame, repeats));
    }
    bench::WriteJsonReport(json_out, all);
  });
}
