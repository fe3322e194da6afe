#include "sextant/fake_camera/frame_generators.h"

#include <fmt/format.h>

#include <algorithm>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <utility>
#include <vector>

#include "sextant/capture/replay.h"
#include "sextant/core/error.h"

namespace sextant {
namespace {

FrameGenerator Cycle(std::shared_ptr<const std::vector<cv::Mat>> frames) {
  return [frames = std::move(frames)](std::uint64_t index) {
    return (*frames)[index % frames->size()];
  };
}

}  // namespace

FrameGenerator MakeReplayFrameGenerator(const std::filesystem::path& path) {
  ReplayOptions replay;
  replay.path = path;
  replay.pacing = ReplayPacing::kAsFastAsPossible;
  const std::unique_ptr<FrameSource> source = OpenReplay(replay);
  auto frames = std::make_shared<std::vector<cv::Mat>>();
  cv::Mat gray;
  FrameStamp stamp;
  for (;;) {
    const ReadStatus status = source->Read(&gray, &stamp);
    if (status == ReadStatus::kEndOfStream) break;
    if (status == ReadStatus::kFrame) frames->push_back(gray.clone());
  }
  if (frames->empty()) ThrowInputError(path, "no frame to cycle for the fake camera");
  return Cycle(std::move(frames));
}

FrameGenerator MakePatternFrameGenerator(int width, int height) {
  if (width < 2 || height < 1 || width > 16384 || height > 16384) {
    throw InputError(fmt::format("fake pattern: bad size {}x{}", width, height));
  }
  constexpr int kFrames = 16, kStep = 3;
  // Smooth noise plus a few hard-edged boxes: texture for features, edges for alignment.
  cv::Mat base(height + kFrames * kStep, width + kFrames * kStep, CV_8UC1);
  cv::RNG rng(20240607);
  rng.fill(base, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(base, base, cv::Size(0, 0), 2.0);
  cv::normalize(base, base, 30, 220, cv::NORM_MINMAX);
  for (int i = 0; i < 12; ++i) {
    const cv::Point corner(rng.uniform(0, base.cols), rng.uniform(0, base.rows));
    const cv::Size size(rng.uniform(4, std::max(5, base.cols / 4)),
                        rng.uniform(4, std::max(5, base.rows / 4)));
    cv::rectangle(base, cv::Rect(corner, size), cv::Scalar(rng.uniform(0, 256)), cv::FILLED);
  }
  auto frames = std::make_shared<std::vector<cv::Mat>>();
  for (int k = 0; k < kFrames; ++k) {
    frames->push_back(base(cv::Rect(k * kStep, (k * kStep) / 2, width, height)).clone());
  }
  return Cycle(std::move(frames));
}

}  // namespace sextant
