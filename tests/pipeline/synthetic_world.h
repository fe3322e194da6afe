// A world the pipeline tests can track exactly and cheaply: random 3D points with random
// descriptors, a smooth camera trajectory, a frame source that stamps the frame number into the
// image, and an extractor that "detects" the projections of the points for that frame. The
// real Localizer runs on it, without SIFT's cost.
#pragma once

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <memory>
#include <random>
#include <thread>

#include "sextant/capture/frame_source.h"
#include "sextant/core/camera.h"
#include "sextant/features/extractor.h"
#include "sextant/map/keypoint_map.h"

namespace sextant::testing {

inline Camera WorldCamera() {
  Camera c;
  c.model = CameraModel::kPinhole;
  c.width = 640;
  c.height = 480;
  c.fx = c.fy = 500;
  c.cx = 319.5;
  c.cy = 239.5;
  return c;
}

inline ExtractorInfo WorldExtractorInfo() {
  return CreateFeatureExtractor(ExtractorOptions{})->Info();
}

inline Rigid3 WorldPose(double t) {
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.1 * std::sin(t), Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(0.05 * std::cos(0.7 * t), Eigen::Vector3d::UnitX()));
  return {q, Eigen::Vector3d(0.3 * std::sin(t), 0.1 * std::cos(t), 0.05 * t)};
}

// The map's training camera is the one the world's frames are taken with (WorldExtractor).
inline std::shared_ptr<KeypointMap> MakeWorldMap(int points, std::uint32_t seed,
                                                 const Eigen::Vector3d& offset,
                                                 const Camera& camera = WorldCamera()) {
  auto map = std::make_shared<KeypointMap>();
  map->extractor = WorldExtractorInfo();
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> x(-3, 3), y(-2, 2), z(5, 8);
  std::uniform_int_distribution<int> byte(0, 60);
  for (int i = 0; i < points; ++i) {
    map->positions.push_back(Eigen::Vector3d(x(random), y(random), z(random)) + offset);
    map->normals.emplace_back(0, 0, 0);
    map->num_visible.push_back(3);
    map->num_detected.push_back(3);
    map->descriptor_offsets.push_back(static_cast<std::uint32_t>(i));
    map->observation_offsets.push_back(0);
    for (int d = 0; d < kDescriptorSize; ++d) {
      map->descriptors.push_back(static_cast<std::uint8_t>(byte(random)));
    }
  }
  map->descriptor_offsets.push_back(static_cast<std::uint32_t>(points));
  map->observation_offsets.push_back(0);
  map->images.push_back({"world", camera, Rigid3{}});
  return map;
}

inline void StampFrameNumber(cv::Mat* gray, std::uint32_t number) {
  std::memcpy(gray->ptr<std::uint8_t>(0), &number, sizeof(number));
}
inline std::uint32_t ReadFrameNumber(const cv::Mat& gray) {
  std::uint32_t number = 0;
  std::memcpy(&number, gray.ptr<std::uint8_t>(0), sizeof(number));
  return number;
}

// Detects the map's points as they project at the frame's time (number / fps), writing into the
// given Features without allocating once their capacity suffices.
class WorldExtractor : public FeatureExtractor {
 public:
  WorldExtractor(std::shared_ptr<const KeypointMap> map, double fps,
                 std::chrono::microseconds cost = {})
      : map_(std::move(map)), fps_(fps), cost_(cost) {}
  ExtractorInfo Info() const override { return WorldExtractorInfo(); }
  void Extract(const cv::Mat& gray, Features* features) override {
    calls_.fetch_add(1, std::memory_order_relaxed);
    if (cost_.count() > 0) std::this_thread::sleep_for(cost_);
    features->Clear();
    const Rigid3 pose = WorldPose(ReadFrameNumber(gray) / fps_);
    const Camera& camera = map_->images.front().camera;
    for (std::size_t i = 0; i < map_->size(); ++i) {
      const Eigen::Vector3d p = pose * map_->positions[i];
      if (p.z() <= 0) continue;
      const Eigen::Vector2d uv = camera.ImageFromCam(p);
      if (uv.x() < 0 || uv.y() < 0 || uv.x() > camera.width - 1 || uv.y() > camera.height - 1) {
        continue;
      }
      features->keypoints.push_back(
          {static_cast<float>(uv.x()), static_cast<float>(uv.y()), 4, 0, 1});
      const std::uint8_t* d = map_->descriptors.data() + i * kDescriptorSize;
      features->descriptors.insert(features->descriptors.end(), d, d + kDescriptorSize);
    }
  }
  void set_cost(std::chrono::microseconds cost) { cost_ = cost; }
  int calls() const { return calls_.load(std::memory_order_relaxed); }

 private:
  std::shared_ptr<const KeypointMap> map_;
  double fps_;
  std::chrono::microseconds cost_;
  std::atomic<int> calls_{0};
};

// `count` frames, one every `interval` (0: as fast as the pipeline takes them), with the frame
// number in the image and source time number / fps.
class WorldSource : public FrameSource {
 public:
  WorldSource(int count, double fps, std::chrono::microseconds interval = {})
      : count_(count), fps_(fps), interval_(interval) {}
  ReadStatus Read(cv::Mat* gray, FrameStamp* stamp) override {
    if (next_ >= count_) {
      state_ = SourceState::kEnded;
      return ReadStatus::kEndOfStream;
    }
    if (interval_.count() > 0) {
      if (next_ == 0) start_ = std::chrono::steady_clock::now();
      std::this_thread::sleep_until(start_ + interval_ * next_);
    }
    if (gray->rows != 480 || gray->cols != 640) gray->create(480, 640, CV_8UC1);
    StampFrameNumber(gray, static_cast<std::uint32_t>(next_));
    const auto now = std::chrono::steady_clock::now().time_since_epoch();
    stamp->sequence = static_cast<std::uint64_t>(next_);
    stamp->capture_monotonic_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(now).count();
    stamp->capture_realtime_ns = stamp->capture_monotonic_ns;
    stamp->source_time_s = next_ / fps_;
    ++next_;
    frames_.fetch_add(1);
    return ReadStatus::kFrame;
  }
  int width() const override { return 640; }
  int height() const override { return 480; }
  double nominal_fps() const override { return fps_; }
  std::string Describe() const override { return "synthetic world"; }
  SourceCounters counters() const override {
    SourceCounters c;
    c.frames = frames_.load();
    return c;
  }
  SourceState state() const override { return state_; }
  std::string last_error() const override { return ""; }

 private:
  int count_;
  double fps_;
  std::chrono::microseconds interval_;
  int next_ = 0;
  std::chrono::steady_clock::time_point start_;
  std::atomic<std::uint64_t> frames_{0};
  std::atomic<SourceState> state_{SourceState::kStreaming};
};

}  // namespace sextant::testing
