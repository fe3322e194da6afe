// The frames a calibration reads: a folder of images (sorted by name), a TUM-style list
// (rgb.txt, read by the replay's parser), or a video (the OpenCV codecs plugin), every
// step-th one.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <string>

namespace sextant::calibration {

enum class FrameStatus : std::uint8_t { kFrame, kUnreadable, kEnd };

class FrameReader {
 public:
  // Throws InputError naming the path: missing, a folder without images, a malformed list, a
  // video that cannot be opened; `step` must be >= 1.
  static std::unique_ptr<FrameReader> Open(const std::filesystem::path& path, int step);
  virtual ~FrameReader() = default;

  // The next sampled frame in grey and its name (the file, or "frame N" of a video, counted
  // from 0). kUnreadable: the name is set and the frame is passed over.
  virtual FrameStatus Read(cv::Mat* gray, std::string* name) = 0;
  // How many frames Read will give; for a video the container's claim, 0 when unknown.
  virtual std::size_t expected_frames() const = 0;
};

}  // namespace sextant::calibration
