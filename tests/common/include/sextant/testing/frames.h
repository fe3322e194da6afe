// Small generated frames for the capture and fake camera tests: each says which frame it is
// through its level, so order and content can be checked after encoding.
#pragma once

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "sextant/capture/frame_source.h"
#include "sextant/testing/data.h"

namespace sextant::testing {

constexpr int kFrameWidth = 64, kFrameHeight = 48;

// Level 20 + 10 i plus a fixed texture, so frames 0..22 stay distinct and inside 8 bits.
inline cv::Mat NumberedFrame(int i, int width = kFrameWidth, int height = kFrameHeight) {
  cv::Mat image(height, width, CV_8UC1);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      image.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(20 + 10 * i + (x * 3 + y * 5) % 16);
    }
  }
  return image;
}

// The NumberedFrame an image is closest to by mean level (tolerates lossy encoding).
inline int FrameNumberOf(const cv::Mat& gray) {
  const double mean = cv::mean(gray)[0];
  int best = -1;
  double best_distance = 1e9;
  for (int i = 0; i < 23; ++i) {
    const double distance = std::abs(cv::mean(NumberedFrame(i, gray.cols, gray.rows))[0] - mean);
    if (distance < best_distance) {
      best_distance = distance;
      best = i;
    }
  }
  return best_distance < 3 ? best : -1;
}

inline std::vector<std::uint8_t> Encode(const std::string& extension, const cv::Mat& image) {
  std::vector<std::uint8_t> bytes;
  cv::imencode(extension, image, bytes);
  return bytes;
}

// A PNG whose header is intact and whose data is garbage.
inline void WriteCorruptPng(const std::filesystem::path& path, int i) {
  std::vector<std::uint8_t> bytes = Encode(".png", NumberedFrame(i));
  for (std::size_t k = 40; k < bytes.size(); ++k) bytes[k] = static_cast<std::uint8_t>(k * 37);
  WriteBytes(path, bytes);
}

// The first 60% of a JPEG: libjpeg decodes it partly with a warning.
inline void WriteTruncatedJpeg(const std::filesystem::path& path, int i) {
  std::vector<std::uint8_t> bytes = Encode(".jpg", NumberedFrame(i));
  bytes.resize(bytes.size() * 6 / 10);
  WriteBytes(path, bytes);
}

// Reads until a frame comes (at most `attempts` calls): a camera may have none ready yet.
inline ReadStatus ReadFrame(FrameSource* source, cv::Mat* gray, FrameStamp* stamp,
                            int attempts = 50) {
  ReadStatus status = ReadStatus::kNoFrame;
  for (int i = 0; i < attempts; ++i) {
    status = source->Read(gray, stamp);
    if (status != ReadStatus::kNoFrame) return status;
  }
  return status;
}

}  // namespace sextant::testing
