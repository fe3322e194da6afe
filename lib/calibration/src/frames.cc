#include "sextant/calibration/frames.h"

#include <fmt/format.h>

#include <algorithm>
#include <fstream>
#include <vector>

#include "sextant/capture/replay.h"
#include "sextant/core/error.h"
#include "sextant/image/gray_decoder.h"
#include "sextant/image/image_files.h"
#include "sextant/image/opencv_codecs.h"

namespace sextant::calibration {
namespace {

namespace fs = std::filesystem;

class FileFrames : public FrameReader {
 public:
  explicit FileFrames(std::vector<std::string> paths) : paths_(std::move(paths)) {}

  FrameStatus Read(cv::Mat* gray, std::string* name) override {
    if (next_ >= paths_.size()) return FrameStatus::kEnd;
    const std::string& path = paths_[next_++];
    *name = path;
    const char* why = nullptr;
    cv::Size size;
    return decoder_.ReadFile(path, 0, 0, gray, &why, &size) == DecodeStatus::kOk
               ? FrameStatus::kFrame
               : FrameStatus::kUnreadable;
  }
  std::size_t expected_frames() const override { return paths_.size(); }

 private:
  std::vector<std::string> paths_;
  std::size_t next_ = 0;
  GrayDecoder decoder_;
};

class VideoFrames : public FrameReader {
 public:
  VideoFrames(std::unique_ptr<VideoReader> video, int step)
      : video_(std::move(video)), step_(step) {}

  FrameStatus Read(cv::Mat* gray, std::string* name) override {
    if (ended_) return FrameStatus::kEnd;
    // Frames between samples are passed over undecoded.
    if (index_ > 0) {
      for (int i = 1; i < step_; ++i) {
        if (!video_->Skip()) return End();
        ++index_;
      }
    }
    if (!video_->Read(gray)) return End();
    *name = fmt::format("frame {}", index_++);
    return FrameStatus::kFrame;
  }
  std::size_t expected_frames() const override {
    const long count = video_->frame_count();
    return count > 0 ? static_cast<std::size_t>((count + step_ - 1) / step_) : 0;
  }

 private:
  FrameStatus End() {
    ended_ = true;
    return FrameStatus::kEnd;
  }
  std::unique_ptr<VideoReader> video_;
  int step_;
  long index_ = 0;
  bool ended_ = false;
};

std::vector<std::string> Sampled(std::vector<std::string> paths, int step) {
  std::vector<std::string> kept;
  for (std::size_t i = 0; i < paths.size(); i += static_cast<std::size_t>(step)) {
    kept.push_back(std::move(paths[i]));
  }
  return kept;
}

}  // namespace

std::unique_ptr<FrameReader> FrameReader::Open(const fs::path& path, int step) {
  if (step < 1) throw InputError("step must be >= 1");
  std::error_code error;
  if (!fs::exists(path, error)) ThrowInputError(path, "no such file or folder");
  if (fs::is_directory(path, error)) {
    std::vector<std::string> paths;
    for (fs::directory_iterator it(path, error), end; !error && it != end; it.increment(error)) {
      const fs::path& file = it->path();
      if (file.filename().string().starts_with(".") || !IsImageFile(file)) continue;
      std::error_code ignored;
      if (it->is_regular_file(ignored)) paths.push_back(file.string());
    }
    if (error) ThrowInputError(path, "cannot list the folder: " + error.message());
    if (paths.empty()) {
      ThrowInputError(path, "the folder has no images (" + ImageExtensionList() + ")");
    }
    std::sort(paths.begin(), paths.end());
    return std::make_unique<FileFrames>(Sampled(std::move(paths), step));
  }
  if (IsImageFile(path)) {
    ThrowInputError(path, "one image cannot calibrate a camera: give a folder, a list or a video");
  }
  if (path.extension() == ".txt") {
    std::ifstream in(path);
    if (!in) ThrowInputError(path, "cannot open the list");
    std::vector<std::string> paths;
    for (ReplayListEntry& entry : ReadReplayList(in, path.string(), path.parent_path())) {
      paths.push_back(std::move(entry.path));
    }
    return std::make_unique<FileFrames>(Sampled(std::move(paths), step));
  }
  std::string why;
  OpenCvCodecs* codecs = LoadOpenCvCodecs(&why);
  if (codecs == nullptr) ThrowInputError(path, "cannot read videos: " + why);
  std::unique_ptr<VideoReader> video = codecs->OpenVideo(path);
  if (video == nullptr)
    ThrowInputError(path, "cannot open as a video (unreadable or unknown format)");
  return std::make_unique<VideoFrames>(std::move(video), step);
}

}  // namespace sextant::calibration
