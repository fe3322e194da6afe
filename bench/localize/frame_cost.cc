// The whole per-frame work of tracking a video, Sextant's or OpenCV's, on one thread: what
// bench/localize/count_instructions runs under qemu to count the instructions a frame costs on
// another architecture. Frames are decoded before the loop, so only tracking is counted.
//
//   bench_frame_cost --map desk.smap --frames video/rgb.txt
//                    --which sextant|sextant-sift|opencv|opencv-sift [--first K] [--count N]
//
// sextant: Localizer::Localize (sextant-sift as the map records it, guided matching from the
// last pose, LO-RANSAC, refinement). opencv: cv::SIFT, FlannBasedMatcher 2-NN with the ratio
// test against the map's descriptors, solvePnPRansac (AP3P) and solvePnPRefineLM. The -sift
// variants run the extraction alone, so that matching and pose are the difference.
#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "sextant/image/gray_decoder.h"
#include "sextant/localize/localizer.h"
#include "sextant/map/map_file.h"

namespace sextant {
namespace {

// The images of a TUM rgb.txt list ("timestamp path" lines, '#' comments).
std::vector<std::filesystem::path> ReadFrameList(const std::filesystem::path& list) {
  std::ifstream in(list);
  if (!in) throw std::runtime_error("cannot read " + list.string());
  std::vector<std::filesystem::path> frames;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    double stamp = 0;
    std::string path;
    if (fields >> stamp >> path) frames.push_back(list.parent_path() / path);
  }
  return frames;
}

struct Result {
  int tracked = 0;
  std::vector<double> ms;
};

using Clock = std::chrono::steady_clock;

Result RunSextant(const std::shared_ptr<const KeypointMap>& map, const std::vector<cv::Mat>& frames,
                  const Camera& camera) {
  LocalizerOptions options;
  options.extractor = ExtractorOptionsFromInfo(map->extractor);
  Localizer localizer(map, options);
  Result result;
  bool have_pose = false;
  Rigid3 last;
  for (const cv::Mat& gray : frames) {
    const auto t0 = Clock::now();
    const LocalizationResult r = localizer.Localize(gray, camera, have_pose ? &last : nullptr);
    result.ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    have_pose = r.pose.verdict != PoseVerdict::kLost;
    if (have_pose) {
      last = r.pose.cam_from_world;
      ++result.tracked;
    }
  }
  return result;
}

Result RunSextantSift(const KeypointMap& map, const std::vector<cv::Mat>& frames) {
  const auto extractor = CreateFeatureExtractor(ExtractorOptionsFromInfo(map.extractor));
  Features features;
  Result result;
  for (const cv::Mat& gray : frames) {
    const auto t0 = Clock::now();
    extractor->Extract(gray, &features);
    result.ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    result.tracked += features.size() > 0;
  }
  return result;
}

// OpenCV's loop; with sift_only, its extraction alone.
Result RunOpenCv(const KeypointMap& map, const std::vector<cv::Mat>& frames, const Camera& camera,
                 bool sift_only) {
  // The map's descriptor rows, each with its keypoint.
  std::vector<std::uint32_t> keypoint_of_row;
  for (std::uint32_t k = 0; k < map.size(); ++k) {
    for (std::uint32_t r = map.descriptor_offsets[k]; r < map.descriptor_offsets[k + 1]; ++r) {
      keypoint_of_row.push_back(k);
    }
  }
  cv::Mat train(static_cast<int>(map.num_descriptors()), kDescriptorSize, CV_8U,
                const_cast<std::uint8_t*>(map.descriptors.data()));
  cv::Mat train_f;
  train.convertTo(train_f, CV_32F);
  cv::FlannBasedMatcher flann;
  flann.add(train_f);
  flann.train();
  auto sift = cv::SIFT::create();
  const cv::Matx33d K(camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
  Result result;
  for (const cv::Mat& gray : frames) {
    const auto t0 = Clock::now();
    std::vector<cv::KeyPoint> keypoints;
    cv::Mat descriptors;
    sift->detectAndCompute(gray, cv::noArray(), keypoints, descriptors);
    if (sift_only) {
      result.ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
      result.tracked += !keypoints.empty();
      continue;
    }
    std::vector<std::vector<cv::DMatch>> knn;
    if (!keypoints.empty()) flann.knnMatch(descriptors, knn, 2);
    std::vector<cv::Point2d> pixels;
    std::vector<cv::Point3d> objects;
    for (const auto& m : knn) {
      if (m.size() < 2 || m[0].distance >= 0.8f * m[1].distance) continue;
      const cv::KeyPoint& k = keypoints[static_cast<std::size_t>(m[0].queryIdx)];
      const Eigen::Vector3d& X =
          map.positions[keypoint_of_row[static_cast<std::size_t>(m[0].trainIdx)]];
      pixels.emplace_back(k.pt.x, k.pt.y);
      objects.emplace_back(X.x(), X.y(), X.z());
    }
    bool tracked = false;
    if (objects.size() >= 6) {
      cv::Mat rvec, tvec;
      std::vector<int> inliers;
      tracked = cv::solvePnPRansac(objects, pixels, K, cv::noArray(), rvec, tvec, false, 10000,
                                   4.0f, 0.9999, inliers, cv::SOLVEPNP_AP3P) &&
                inliers.size() >= 12;
      if (tracked) {
        std::vector<cv::Point3d> in_obj;
        std::vector<cv::Point2d> in_px;
        for (int i : inliers) {
          in_obj.push_back(objects[static_cast<std::size_t>(i)]);
          in_px.push_back(pixels[static_cast<std::size_t>(i)]);
        }
        cv::solvePnPRefineLM(in_obj, in_px, K, cv::noArray(), rvec, tvec);
      }
    }
    result.ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    result.tracked += tracked;
  }
  return result;
}

}  // namespace
}  // namespace sextant

int main(int argc, char** argv) {
  using namespace sextant;
  CLI::App app("One thread tracking a video, Sextant's way or OpenCV's (for instruction counts)");
  std::filesystem::path map_path, frame_list;
  std::string which;
  int first = 0, count = 10;
  app.add_option("--map", map_path, "the map (.smap)")->required();
  app.add_option("--frames", frame_list, "the video's TUM rgb.txt")->required();
  app.add_option("--which", which, "sextant, sextant-sift, opencv or opencv-sift")
      ->required()
      ->check(CLI::IsMember({"sextant", "sextant-sift", "opencv", "opencv-sift"}));
  app.add_option("--first", first, "first frame (default 0)")->check(CLI::NonNegativeNumber);
  app.add_option("--count", count, "frames to track (default 10; 0: the set-up alone)")
      ->check(CLI::NonNegativeNumber);
  CLI11_PARSE(app, argc, argv);
  try {
    cv::setNumThreads(1);  // one core, and one stream of instructions to count
    auto map = std::make_shared<const KeypointMap>(ReadMap(map_path));
    if (map->images.empty()) throw std::runtime_error("the map has no training camera");
    const std::vector<std::filesystem::path> list = ReadFrameList(frame_list);
    if (static_cast<std::size_t>(first + count) > list.size()) {
      throw std::runtime_error(fmt::format("{} holds {} frames, fewer than --first {} --count {}",
                                           frame_list.string(), list.size(), first, count));
    }
    std::vector<cv::Mat> frames;
    for (int i = first; i < first + count; ++i) {
      frames.push_back(ReadGrayImage(list[static_cast<std::size_t>(i)]));
    }
    const Camera& camera = map->images.front().camera;
    const Result r = which == "sextant" ? RunSextant(map, frames, camera)
                     : which == "sextant-sift"
                         ? RunSextantSift(*map, frames)
                         : RunOpenCv(*map, frames, camera, which == "opencv-sift");
    if (count == 0) {
      fmt::print("{}: set-up only\n", which);
      return 0;
    }
    std::vector<double> sorted = r.ms;
    std::sort(sorted.begin(), sorted.end());
    fmt::print(
        "{}: {} frames of {}x{}, {} tracked (or with features), median {:.2f} ms per frame\n",
        which, count, frames.front().cols, frames.front().rows, r.tracked,
        sorted[sorted.size() / 2]);
  } catch (const std::exception& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return 1;
  }
  return 0;
}
