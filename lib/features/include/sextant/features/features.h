// Keypoints and 128-byte SIFT descriptors, and the identity of the extractor that made them.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace sextant {

inline constexpr int kDescriptorSize = 128;

struct Keypoint {
  float x = 0, y = 0;     // pixels, Sextant convention (centre of the top-left pixel = (0,0))
  float scale = 0;        // diameter of the meaningful neighbourhood, pixels (OpenCV's size)
  float orientation = 0;  // degrees, [0, 360)
  float response = 0;
};

// Keypoints with their descriptors stored row-major, one 128-byte row per keypoint.
struct Features {
  std::vector<Keypoint> keypoints;
  std::vector<std::uint8_t> descriptors;

  std::size_t size() const { return keypoints.size(); }
  std::span<const std::uint8_t, kDescriptorSize> Descriptor(std::size_t i) const {
    return std::span<const std::uint8_t, kDescriptorSize>(descriptors.data() + i * kDescriptorSize,
                                                          kDescriptorSize);
  }
  void Clear() {
    keypoints.clear();
    descriptors.clear();
  }
};

// What made a set of descriptors. Descriptors from extractors with different identities are not
// comparable: the tracker refuses a map whose extractor differs from its own.
struct ExtractorInfo {
  std::string name;      // e.g. "opencv-sift"
  std::string version;   // of the implementation, e.g. OpenCV's version
  std::string settings;  // canonical "key=value;..." of every option that changes descriptors

  bool operator==(const ExtractorInfo&) const = default;
  std::string ToString() const { return name + " " + version + " [" + settings + "]"; }
};

}  // namespace sextant
