// The bytes a UVC camera sends for a grey scene, in each pixel format the fake camera offers.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <opencv2/core/mat.hpp>

namespace sextant::internal {

bool IsFakeFourcc(std::uint32_t fourcc);                  // GREY, YUYV, MJPEG or RGB24
const char* FakeFourccDescription(std::uint32_t fourcc);  // the text ENUM_FMT reports

// Where a frame goes in a buffer: bytes per line (0 when compressed) and the buffer size.
struct FrameLayout {
  int bytesperline = 0;
  std::size_t sizeimage = 0;
};
// Uncompressed lines get `row_padding` bytes more; MJPEG gets turbojpeg's worst case.
FrameLayout FakeFrameLayout(std::uint32_t fourcc, cv::Size size, int row_padding);

// Writes frames into buffers. Its scratch images are kept, so that only the first frame at a
// size allocates (and libjpeg's own pools, for MJPEG).
class FakeFrameWriter {
 public:
  explicit FakeFrameWriter(int jpeg_quality);  // throws InputError when turbojpeg fails
  ~FakeFrameWriter();
  FakeFrameWriter(const FakeFrameWriter&) = delete;
  FakeFrameWriter& operator=(const FakeFrameWriter&) = delete;

  // `frame` (any type and size: made grey, resized to `size`; empty: black) into `out`, which
  // holds `capacity` bytes laid out as FakeFrameLayout gives. Returns the bytes used (0 when
  // MJPEG compression fails).
  std::size_t Write(cv::Mat frame, std::uint32_t fourcc, cv::Size size, int bytesperline,
                    std::uint8_t* out, std::size_t capacity);

 private:
  int jpeg_quality_;
  cv::Mat converted_, resized_, bgr_;
  struct CompressorDeleter {
    void operator()(void* handle) const noexcept;  // tjDestroy
  };
  std::unique_ptr<void, CompressorDeleter> compressor_;  // tjhandle
};

}  // namespace sextant::internal
