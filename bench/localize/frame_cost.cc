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

#include "bench_data.h"
#include "opencv_baseline.h"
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
  options.extractor = TrackerExtractorOptions(map->extractor);  // as sextantd extracts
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
  const auto extractor = CreateFeatureExtractor(TrackerExtractorOptions(map.extractor));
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
  bench::OpenCvBaseline baseline(map, camera, /*every_descriptor=*/true);
  Result result;
  for (const cv::Mat& gray : frames) {
    const auto t0 = Clock::now();
    bench::OpenCvBaseline::Frame frame;
    baseline.Extract(gray, &frame);
    if (sift_only) {
      result.tracked += !frame.keypoints.empty();
    } else {
      baseline.MatchAndSolve(&frame, /*refine=*/true);
      result.tracked += frame.tracked;
    }
    result.ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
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
  return bench::RunOrReport([&] {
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
      return;
    }
    std::vector<double> sorted = r.ms;
    std::sort(sorted.begin(), sorted.end());
    fmt::print(
        "{}: {} frames of {}x{}, {} tracked (or with features), median {:.2f} ms per frame\n",
        which, count, frames.front().cols, frames.front().rows, r.tracked,
        sorted[sorted.size() / 2]);
  });
}
