// The OpenCV codecs plugin (opencv_codecs.h): the only code that links imgcodecs and videoio
// for the programs that load it.
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "sextant/image/gray.h"
#include "sextant/image/opencv_codecs.h"

namespace sextant {
namespace {

class CvVideoReader final : public VideoReader {
 public:
  explicit CvVideoReader(cv::VideoCapture video) : video_(std::move(video)) {
    fps_ = video_.get(cv::CAP_PROP_FPS);
    frame_count_ = static_cast<long>(std::max(0.0, video_.get(cv::CAP_PROP_FRAME_COUNT)));
  }
  bool Read(cv::Mat* gray) noexcept override {
    try {
      if (!video_.read(frame_) || frame_.empty()) return false;
      return ToGray(frame_, gray);
    } catch (...) {
      return false;
    }
  }
  bool Skip() noexcept override {
    try {
      return video_.grab();
    } catch (...) {
      return false;
    }
  }
  double fps() const override { return fps_; }
  long frame_count() const override { return frame_count_; }

 private:
  cv::VideoCapture video_;
  cv::Mat frame_;
  double fps_ = 0;
  long frame_count_ = 0;
};

class CvCodecs final : public OpenCvCodecs {
 public:
  bool DecodeGray(const std::uint8_t* data, std::size_t size, cv::Mat* gray) noexcept override {
    try {
      const cv::Mat bytes(1, static_cast<int>(size), CV_8UC1, const_cast<std::uint8_t*>(data));
      const cv::Mat decoded = cv::imdecode(bytes, cv::IMREAD_ANYCOLOR);
      return !decoded.empty() && ToGray(decoded, gray);
    } catch (...) {
      return false;
    }
  }

  // Not CAP_ANY: probing every backend (GStreamer, cameras, image sequences) is slow, noisy on
  // stderr, and leaks inside libusb.
  std::unique_ptr<VideoReader> OpenVideo(const std::filesystem::path& path) noexcept override {
    for (const int backend : {cv::CAP_FFMPEG, cv::CAP_OPENCV_MJPEG}) {
      try {
        cv::VideoCapture video;
        if (video.open(path.string(), backend)) {
          return std::make_unique<CvVideoReader>(std::move(video));
        }
      } catch (...) {
      }
    }
    return nullptr;
  }
};

}  // namespace
}  // namespace sextant

extern "C" __attribute__((visibility("default"))) sextant::OpenCvCodecs* sextant_opencv_codecs() {
  static sextant::CvCodecs codecs;
  return &codecs;
}
