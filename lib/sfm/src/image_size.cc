#include "image_size.h"

#include <opencv2/imgcodecs.hpp>

#include <array>
#include <cstdint>
#include <fstream>

namespace sextant::internal {
namespace {

std::uint32_t BigEndian(const unsigned char* p, int n) {
  std::uint32_t value = 0;
  for (int i = 0; i < n; ++i) value = (value << 8) | p[i];
  return value;
}

bool ReadExactly(std::istream& in, unsigned char* out, std::size_t n) {
  in.read(reinterpret_cast<char*>(out), static_cast<std::streamsize>(n));
  return static_cast<std::size_t>(in.gcount()) == n;
}

std::optional<std::pair<int, int>> Checked(std::uint32_t width, std::uint32_t height) {
  if (width == 0 || height == 0 || width > 1u << 30 || height > 1u << 30) return std::nullopt;
  return std::pair<int, int>(static_cast<int>(width), static_cast<int>(height));
}

std::optional<std::pair<int, int>> PngSize(std::istream& in) {
  // Signature (8), IHDR length (4) and type (4), then width and height.
  std::array<unsigned char, 24> header{};
  if (!ReadExactly(in, header.data(), header.size())) return std::nullopt;
  if (header[12] != 'I' || header[13] != 'H' || header[14] != 'D' || header[15] != 'R') {
    return std::nullopt;
  }
  return Checked(BigEndian(&header[16], 4), BigEndian(&header[20], 4));
}

std::optional<std::pair<int, int>> JpegSize(std::istream& in) {
  in.seekg(2);
  for (;;) {
    unsigned char byte = 0;
    if (!ReadExactly(in, &byte, 1)) return std::nullopt;
    if (byte != 0xFF) return std::nullopt;
    unsigned char marker = 0xFF;
    while (marker == 0xFF) {  // fill bytes
      if (!ReadExactly(in, &marker, 1)) return std::nullopt;
    }
    if (marker == 0xD8 || marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7)) continue;
    if (marker == 0xD9 || marker == 0xDA) return std::nullopt;  // no frame header before data
    std::array<unsigned char, 2> length_bytes{};
    if (!ReadExactly(in, length_bytes.data(), 2)) return std::nullopt;
    const std::uint32_t length = BigEndian(length_bytes.data(), 2);
    if (length < 2) return std::nullopt;
    const bool is_frame =
        marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
    if (is_frame) {
      std::array<unsigned char, 5> frame{};  // precision, height, width
      if (length < 7 || !ReadExactly(in, frame.data(), frame.size())) return std::nullopt;
      return Checked(BigEndian(&frame[3], 2), BigEndian(&frame[1], 2));
    }
    in.seekg(length - 2, std::ios::cur);
    if (!in) return std::nullopt;
  }
}

}  // namespace

std::optional<std::pair<int, int>> ReadImageSize(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  std::array<unsigned char, 8> magic{};
  if (!ReadExactly(in, magic.data(), magic.size())) return std::nullopt;
  constexpr std::array<unsigned char, 8> kPng = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  std::optional<std::pair<int, int>> size;
  if (magic == kPng) {
    in.seekg(0);
    size = PngSize(in);
  } else if (magic[0] == 0xFF && magic[1] == 0xD8) {
    size = JpegSize(in);
  }
  if (size) return size;
  // Other formats, or a header this parser does not follow: let OpenCV decode the whole file.
  const cv::Mat image = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  if (image.empty()) return std::nullopt;
  return Checked(static_cast<std::uint32_t>(image.cols), static_cast<std::uint32_t>(image.rows));
}

}  // namespace sextant::internal
