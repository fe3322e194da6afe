// SIFT extractors side by side on the same frames in the same run: sextant-sift (first octave 0
// and -1), OpenCV's SIFT (through Sextant's opencv-sift) and VLFeat's vl_sift (first octave 0
// and -1). Per frame size: median time per frame, keypoints, ratio to OpenCV; per warp:
// repeatability and descriptor matching precision. A Markdown table and JSON.
//
//   bench_sift [--data DIR] [--synth DIR] [--frames N] [--repeats N] [--json OUT]
//
// Frames: the first N images of each shared scene, centre-cropped to the aspect and resized
// (INTER_AREA) to 640x480 and 1280x720, and the first N video frames of a `sextant synth`
// folder (640x480 as rendered). One thread (cv::setNumThreads(1)).
#include <fmt/format.h>

extern "C" {
#include <vl/sift.h>
}

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
#include <iostream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "bench_data.h"
#include "sextant/core/atomic_file.h"
#include "sextant/core/statistics.h"
#include "sextant/features/extractor.h"
#include "sextant/features/sextant_sift.h"
#include "sextant/image/gray_decoder.h"

namespace sextant {
namespace {

using Clock = std::chrono::steady_clock;

// VLFeat's SIFT with OpenCV-like settings: 3 levels per octave, peak threshold 0.04 / 3 on a
// [0, 1] image (OpenCV's contrast threshold), edge threshold 10, descriptors as bytes
// min(255, 512 v) like OpenCV's.
class VlFeatSift final : public FeatureExtractor {
 public:
  explicit VlFeatSift(int first_octave) : first_octave_(first_octave) {}
  ~VlFeatSift() override {
    if (filter_ != nullptr) vl_sift_delete(filter_);
  }
  VlFeatSift(const VlFeatSift&) = delete;
  VlFeatSift& operator=(const VlFeatSift&) = delete;

  ExtractorInfo Info() const override {
    return {"vlfeat-sift", "0.9.21", fmt::format("first_octave={}", first_octave_)};
  }

  void Extract(const cv::Mat& gray, Features* features) override {
    if (filter_ == nullptr || gray.cols != width_ || gray.rows != height_) {
      if (filter_ != nullptr) vl_sift_delete(filter_);
      width_ = gray.cols;
      height_ = gray.rows;
      filter_ = vl_sift_new(width_, height_, -1, 3, first_octave_);
      vl_sift_set_peak_thresh(filter_, 0.04 / 3);
      vl_sift_set_edge_thresh(filter_, 10);
      pixels_.resize(static_cast<std::size_t>(width_) * height_);
    }
    for (int y = 0; y < height_; ++y) {
      const std::uint8_t* row = gray.ptr<std::uint8_t>(y);
      for (int x = 0; x < width_; ++x) {
        pixels_[static_cast<std::size_t>(y) * width_ + x] = row[x] / 255.0f;
      }
    }
    features->Clear();
    int status = vl_sift_process_first_octave(filter_, pixels_.data());
    while (status != VL_ERR_EOF) {
      vl_sift_detect(filter_);
      const VlSiftKeypoint* keys = vl_sift_get_keypoints(filter_);
      const int n = vl_sift_get_nkeypoints(filter_);
      for (int i = 0; i < n; ++i) {
        double angles[4];
        const int m = vl_sift_calc_keypoint_orientations(filter_, angles, keys + i);
        for (int j = 0; j < m; ++j) {
          float d[kDescriptorSize];
          vl_sift_calc_keypoint_descriptor(filter_, d, keys + i, angles[j]);
          features->keypoints.push_back({keys[i].x, keys[i].y, 2 * keys[i].sigma,
                                         static_cast<float>(angles[j] * 180 / M_PI), 0});
          for (float v : d) {
            features->descriptors.push_back(
                static_cast<std::uint8_t>(std::min(255.0f, std::round(512 * v))));
          }
        }
      }
      status = vl_sift_process_next_octave(filter_);
    }
  }

 private:
  int first_octave_;
  int width_ = 0, height_ = 0;
  VlSiftFilt* filter_ = nullptr;
  std::vector<float> pixels_;
};

struct Candidate {
  std::string name;
  std::function<std::unique_ptr<FeatureExtractor>()> make;
};

std::vector<Candidate> Candidates() {
  auto sextant = [](int first_octave, int threads) {
    return [first_octave, threads] {
      ExtractorOptions o;
      o.implementation = "sextant-sift";
      o.sextant_sift.first_octave = first_octave;
      o.sextant_sift.threads = threads;
      return CreateFeatureExtractor(o);
    };
  };
  return {
      {"sextant-sift (first octave 0)", sextant(0, 1)},
      {"sextant-sift (first octave -1)", sextant(-1, 1)},
      {"opencv-sift (OpenCV 4.6, doubled)", [] { return CreateFeatureExtractor({}); }},
      {"vlfeat (first octave 0)",
       [] { return std::unique_ptr<FeatureExtractor>(new VlFeatSift(0)); }},
      {"vlfeat (first octave -1)",
       [] { return std::unique_ptr<FeatureExtractor>(new VlFeatSift(-1)); }},
      // The daemon's extract_threads: the blurs and descriptors of one image on two threads.
      {"sextant-sift (first octave 0, 2 threads)", sextant(0, 2)},
  };
}
constexpr std::size_t kOpenCv = 2;  // index of the reference in Candidates()

cv::Mat CropResize(const cv::Mat& full, int width, int height) {
  const double aspect = static_cast<double>(width) / height;
  int crop_w = full.cols, crop_h = static_cast<int>(std::lround(full.cols / aspect));
  if (crop_h > full.rows) {
    crop_h = full.rows;
    crop_w = static_cast<int>(std::lround(full.rows * aspect));
  }
  cv::Mat out;
  cv::resize(full(cv::Rect((full.cols - crop_w) / 2, (full.rows - crop_h) / 2, crop_w, crop_h)),
             out, {width, height}, 0, 0, cv::INTER_AREA);
  return out;
}

struct FrameSet {
  std::string label;
  std::vector<cv::Mat> frames;
};

struct Warp {
  std::string name;
  cv::Matx23d matrix;  // source pixel -> warped pixel (centres at integers)
  double scale;        // sqrt(|det|)
};

std::vector<Warp> Warps(cv::Size size) {
  const cv::Point2f centre(static_cast<float>(size.width - 1) / 2,
                           static_cast<float>(size.height - 1) / 2);
  std::vector<Warp> warps;
  warps.push_back({"similarity 20 deg, 0.8x", cv::getRotationMatrix2D(centre, 20, 0.8), 0.8});
  warps.push_back({"similarity 45 deg, 1.2x", cv::getRotationMatrix2D(centre, 45, 1.2), 1.2});
  // Affine: 10 degrees of rotation after an anisotropic scale with shear.
  const cv::Matx22d rotation(std::cos(0.1745), -std::sin(0.1745), std::sin(0.1745),
                             std::cos(0.1745));
  const cv::Matx22d a = rotation * cv::Matx22d(1.1, 0.2, 0, 0.85);
  const cv::Vec2d c(centre.x, centre.y);
  const cv::Vec2d t = c - a * c;
  warps.push_back({"affine (1.1x, 0.85y, shear 0.2, 10 deg)",
                   cv::Matx23d(a(0, 0), a(0, 1), t[0], a(1, 0), a(1, 1), t[1]),
                   std::sqrt(std::abs(cv::determinant(a)))});
  return warps;
}

cv::Point2d Apply(const cv::Matx23d& m, double x, double y) {
  return {m(0, 0) * x + m(0, 1) * y + m(0, 2), m(1, 0) * x + m(1, 1) * y + m(1, 2)};
}

cv::Mat AsFloat(const Features& f) {
  cv::Mat bytes(static_cast<int>(f.size()), kDescriptorSize, CV_8U,
                const_cast<std::uint8_t*>(f.descriptors.data()));
  cv::Mat out;
  bytes.convertTo(out, CV_32F);
  return out;
}

struct WarpScore {
  int considered = 0, repeated = 0, accepted = 0, correct = 0;
};

// Repeatability: a's keypoints that land inside b (10 px margin) and have a keypoint of b within
// 1.5 px at a scale within 25% of the warped one. Matching: each such keypoint's nearest
// descriptor in b with Lowe's ratio 0.8; correct when within 3 px of the warped position.
WarpScore ScoreWarp(const Features& a, const Features& b, const Warp& warp, cv::Size size) {
  WarpScore s;
  if (a.size() == 0 || b.size() < 2) return s;
  std::vector<std::vector<cv::DMatch>> knn;
  cv::BFMatcher(cv::NORM_L2).knnMatch(AsFloat(a), AsFloat(b), knn, 2);
  constexpr double kMargin = 10;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const Keypoint& p = a.keypoints[i];
    const cv::Point2d w = Apply(warp.matrix, p.x, p.y);
    if (w.x < kMargin || w.y < kMargin || w.x > size.width - 1 - kMargin ||
        w.y > size.height - 1 - kMargin) {
      continue;
    }
    ++s.considered;
    for (const Keypoint& q : b.keypoints) {
      if (std::hypot(q.x - w.x, q.y - w.y) < 1.5 &&
          std::abs(std::log(q.scale / (p.scale * warp.scale))) < std::log(1.25)) {
        ++s.repeated;
        break;
      }
    }
    const auto& m = knn[i];
    if (m.size() == 2 && m[0].distance < 0.8f * m[1].distance) {
      ++s.accepted;
      const Keypoint& q = b.keypoints[static_cast<std::size_t>(m[0].trainIdx)];
      if (std::hypot(q.x - w.x, q.y - w.y) < 3) ++s.correct;
    }
  }
  return s;
}

nlohmann::json RunFrameSet(const FrameSet& set, int repeats, bool with_warps) {
  const std::vector<Candidate> candidates = Candidates();
  const std::size_t n = candidates.size();
  std::vector<std::unique_ptr<FeatureExtractor>> extractors(n);
  std::vector<std::vector<double>> ms(n);
  std::vector<double> keypoints(n, 0), first_call_ms(n, 0);
  std::vector<SiftStageTimes> stages(n);  // summed, sextant-sift only
  Features f;
  // The first call on a fresh extractor (buffers sized), then repetitions interleaved over
  // extractors and frames so that the machine's drift hits all alike.
  for (std::size_t e = 0; e < n; ++e) {
    const auto t0 = Clock::now();
    extractors[e] = candidates[e].make();
    extractors[e]->Extract(set.frames[0], &f);
    first_call_ms[e] = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  }
  for (int r = 0; r < repeats; ++r) {
    for (const cv::Mat& frame : set.frames) {
      for (std::size_t e = 0; e < n; ++e) {
        const auto t0 = Clock::now();
        extractors[e]->Extract(frame, &f);
        ms[e].push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
        if (r == 0) {
          keypoints[e] += static_cast<double>(f.size()) / static_cast<double>(set.frames.size());
        }
        if (const auto* ours = dynamic_cast<const SextantSiftExtractor*>(extractors[e].get())) {
          const SiftStageTimes& t = ours->last_stage_times();
          stages[e].pyramid_ms += t.pyramid_ms;
          stages[e].detection_ms += t.detection_ms;
          stages[e].orientation_ms += t.orientation_ms;
          stages[e].descriptor_ms += t.descriptor_ms;
        }
      }
    }
  }
  const cv::Size size = set.frames[0].size();
  fmt::print("\n### {} ({} frames x {} repeats, {}x{})\n\n", set.label, set.frames.size(), repeats,
             size.width, size.height);
  fmt::print("| extractor | median ms | min ms | keypoints | OpenCV ms / this | first call ms |\n");
  fmt::print("|---|---|---|---|---|---|\n");
  nlohmann::json speed = nlohmann::json::array();
  const double reference = Median(ms[kOpenCv]);
  for (std::size_t e = 0; e < n; ++e) {
    const double median = Median(ms[e]);
    const double min = *std::min_element(ms[e].begin(), ms[e].end());
    fmt::print("| {} | {:.2f} | {:.2f} | {:.0f} | {:.2f} | {:.1f} |\n", candidates[e].name, median,
               min, keypoints[e], reference / median, first_call_ms[e]);
    speed.push_back({{"extractor", candidates[e].name},
                     {"median_ms", median},
                     {"min_ms", min},
                     {"keypoints_per_frame", keypoints[e]},
                     {"opencv_over_this", reference / median},
                     {"first_call_ms", first_call_ms[e]},
                     {"ms", ms[e]}});
  }
  // Where sextant-sift's time goes (mean over the timed calls), and its buffers.
  fmt::print(
      "\n| sextant-sift | pyramid ms | detection ms | orientation ms | descriptor ms | "
      "buffers MB |\n|---|---|---|---|---|---|\n");
  nlohmann::json stage_rows = nlohmann::json::array();
  for (std::size_t e = 0; e < n; ++e) {
    const auto* ours = dynamic_cast<const SextantSiftExtractor*>(extractors[e].get());
    if (ours == nullptr) continue;
    const double calls = static_cast<double>(ms[e].size());
    const SiftStageTimes& t = stages[e];
    const double mb = static_cast<double>(ours->buffer_bytes()) / (1 << 20);
    fmt::print("| {} | {:.2f} | {:.2f} | {:.2f} | {:.2f} | {:.1f} |\n", candidates[e].name,
               t.pyramid_ms / calls, t.detection_ms / calls, t.orientation_ms / calls,
               t.descriptor_ms / calls, mb);
    stage_rows.push_back({{"extractor", candidates[e].name},
                          {"pyramid_ms", t.pyramid_ms / calls},
                          {"detection_ms", t.detection_ms / calls},
                          {"orientation_ms", t.orientation_ms / calls},
                          {"descriptor_ms", t.descriptor_ms / calls},
                          {"buffer_mb", mb}});
  }
  nlohmann::json warps = nlohmann::json::array();
  if (with_warps) {
    fmt::print("\n| warp | extractor | repeatability | matches (ratio 0.8) | precision |\n");
    fmt::print("|---|---|---|---|---|\n");
    for (const Warp& warp : Warps(size)) {
      for (std::size_t e = 0; e < n; ++e) {
        WarpScore total;
        for (const cv::Mat& frame : set.frames) {
          cv::Mat warped;
          cv::warpAffine(frame, warped, warp.matrix, size, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
          Features a, b;
          extractors[e]->Extract(frame, &a);
          extractors[e]->Extract(warped, &b);
          const WarpScore s = ScoreWarp(a, b, warp, size);
          total.considered += s.considered;
          total.repeated += s.repeated;
          total.accepted += s.accepted;
          total.correct += s.correct;
        }
        const double repeatability = total.considered ? 1.0 * total.repeated / total.considered : 0;
        const double precision = total.accepted ? 1.0 * total.correct / total.accepted : 0;
        fmt::print("| {} | {} | {:.3f} | {} | {:.3f} |\n", warp.name, candidates[e].name,
                   repeatability, total.accepted, precision);
        warps.push_back({{"warp", warp.name},
                         {"extractor", candidates[e].name},
                         {"keypoints_in_view", total.considered},
                         {"repeated", total.repeated},
                         {"repeatability", repeatability},
                         {"matches", total.accepted},
                         {"correct_matches", total.correct},
                         {"precision", precision}});
      }
    }
  }
  std::cout.flush();
  return {{"frames", set.label}, {"width", size.width},          {"height", size.height},
          {"speed", speed},      {"sextant_stages", stage_rows}, {"warps", warps}};
}

}  // namespace
}  // namespace sextant

int main(int argc, char** argv) {
  using namespace sextant;
  CLI::App app("SIFT extraction: Sextant's and VLFeat's against OpenCV's, on the shared scenes");
  std::filesystem::path data, synth;
  int frames = 3, repeats = 5;
  std::string json_out;
  bench::AddDataOption(app, &data);
  app.add_option("--synth", synth, "also a rendered scene's frames (a `sextant synth` folder)")
      ->check(CLI::ExistingDirectory);
  app.add_option("--frames", frames, "frames per scene (default 3)")->check(CLI::Range(1, 1000000));
  app.add_option("--repeats", repeats, "timed runs per frame (default 5)")
      ->check(CLI::Range(1, 1000000));
  app.add_option("--json", json_out, "write the results as JSON");
  CLI11_PARSE(app, argc, argv);
  return bench::RunOrReport([&] {
    cv::setNumThreads(1);
    fmt::print("sextant-sift {} vectorised for {}\n", kSextantSiftVersion,
               SextantSiftInstructionSet());
    std::vector<FrameSet> sets;
    for (const auto& [w, h] : {std::pair{640, 480}, std::pair{1280, 720}}) {
      FrameSet set{fmt::format("shared scenes at {}x{}", w, h), {}};
      for (const char* scene :
           {"strecha_fountain_P11_quarter", "strecha_fountain_P11", "strecha_herzjesu_P25"}) {
        std::vector<std::filesystem::path> images;
        for (const auto& entry : std::filesystem::directory_iterator(data / scene / "images")) {
          images.push_back(entry.path());
        }
        std::sort(images.begin(), images.end());
        for (int i = 0; i < frames && i < static_cast<int>(images.size()); ++i) {
          set.frames.push_back(
              CropResize(ReadGrayImage(images[static_cast<std::size_t>(i)]), w, h));
        }
      }
      sets.push_back(std::move(set));
    }
    if (!synth.empty()) {
      FrameSet set{"built-in desk scene video (sextant synth)", {}};
      for (int i = 0; i < frames; ++i) {
        set.frames.push_back(
            ReadGrayImage(synth / "video" / "frames" / fmt::format("{:06d}.png", i * 5)));
      }
      sets.push_back(std::move(set));
    }
    nlohmann::json all = nlohmann::json::array();
    for (const FrameSet& set : sets) all.push_back(RunFrameSet(set, repeats, true));
    bench::WriteJsonReport(json_out, {{"instruction_set", SextantSiftInstructionSet()},
                                      {"sextant_sift_version", kSextantSiftVersion},
                                      {"frame_sets", all}});
  });
}
