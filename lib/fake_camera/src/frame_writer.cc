#include "frame_writer.h"

#include <linux/videodev2.h>
#include <turbojpeg.h>

#include <cstring>
#include <opencv2/imgproc.hpp>

#include "sextant/core/error.h"
#include "sextant/image/gray.h"

namespace sextant::internal {
namespace {

int BytesPerPixel(std::uint32_t fourcc) {
  switch (fourcc) {
    case V4L2_PIX_FMT_GREY:
      return 1;
    case V4L2_PIX_FMT_YUYV:
      return 2;
    case V4L2_PIX_FMT_RGB24:
      return 3;
    default:
      return 0;  // compressed
  }
}

}  // namespace

bool IsFakeFourcc(std::uint32_t fourcc) {
  return fourcc == V4L2_PIX_FMT_GREY || fourcc == V4L2_PIX_FMT_YUYV ||
         fourcc == V4L2_PIX_FMT_MJPEG || fourcc == V4L2_PIX_FMT_RGB24;
}

const char* FakeFourccDescription(std::uint32_t fourcc) {
  switch (fourcc) {
    case V4L2_PIX_FMT_GREY:
      return "8-bit Greyscale";
    case V4L2_PIX_FMT_YUYV:
      return "YUYV 4:2:2";
    case V4L2_PIX_FMT_MJPEG:
      return "Motion-JPEG";
    case V4L2_PIX_FMT_RGB24:
      return "24-bit RGB 8-8-8";
    default:
      return "?";
  }
}

FrameLayout FakeFrameLayout(std::uint32_t fourcc, cv::Size size, int row_padding) {
  const int pixel_bytes = BytesPerPixel(fourcc);
  if (pixel_bytes == 0) {
    return {0, static_cast<std::size_t>(tjBufSize(size.width, size.height, TJSAMP_422))};
  }
  const int bytesperline = size.width * pixel_bytes + row_padding;
  return {bytesperline,
          static_cast<std::size_t>(bytesperline) * static_cast<std::size_t>(size.height)};
}

FakeFrameWriter::FakeFrameWriter(int jpeg_quality)
    : jpeg_quality_(jpeg_quality), compressor_(tjInitCompress()) {
  if (compressor_ == nullptr) throw InputError("fake: cannot create a turbojpeg compressor");
}

FakeFrameWriter::~FakeFrameWriter() = default;

void FakeFrameWriter::CompressorDeleter::operator()(void* handle) const noexcept {
  tjDestroy(static_cast<tjhandle>(handle));
}

std::size_t FakeFrameWriter::Write(cv::Mat frame, std::uint32_t fourcc, cv::Size size,
                                   int bytesperline, std::uint8_t* out, std::size_t capacity) {
  if (frame.empty()) frame = cv::Mat::zeros(size, CV_8UC1);
  if (frame.type() != CV_8UC1) {
    if (!ToGray(frame, &converted_)) converted_ = cv::Mat::zeros(size, CV_8UC1);
    frame = converted_;
  }
  if (frame.size() != size) {
    cv::resize(frame, resized_, size, 0, 0, cv::INTER_AREA);
    frame = resized_;
  }
  const auto line = static_cast<std::size_t>(bytesperline);
  switch (fourcc) {
    case V4L2_PIX_FMT_GREY:
      for (int y = 0; y < size.height; ++y) {
        std::memcpy(out + static_cast<std::size_t>(y) * line, frame.ptr<std::uint8_t>(y),
                    static_cast<std::size_t>(size.width));
      }
      return line * static_cast<std::size_t>(size.height);
    case V4L2_PIX_FMT_YUYV:
    case V4L2_PIX_FMT_RGB24: {
      const bool yuyv = fourcc == V4L2_PIX_FMT_YUYV;
      for (int y = 0; y < size.height; ++y) {
        const std::uint8_t* in = frame.ptr<std::uint8_t>(y);
        std::uint8_t* row = out + static_cast<std::size_t>(y) * line;
        for (int x = 0; x < size.width; ++x) {
          if (yuyv) {
            row[2 * x] = in[x];
            row[2 * x + 1] = 128;  // neutral chroma: a grey scene
          } else {
            row[3 * x] = row[3 * x + 1] = row[3 * x + 2] = in[x];
          }
        }
      }
      return line * static_cast<std::size_t>(size.height);
    }
    default: {  // MJPEG: 4:2:2 colour like a UVC camera's, so decoding takes the real path
      cv::cvtColor(frame, bgr_, cv::COLOR_GRAY2BGR);
      unsigned char* jpeg = out;
      auto jpeg_size = static_cast<unsigned long>(capacity);
      if (tjCompress2(compressor_.get(), bgr_.data, size.width, static_cast<int>(bgr_.step[0]),
                      size.height, TJPF_BGR, &jpeg, &jpeg_size, TJSAMP_422, jpeg_quality_,
                      TJFLAG_NOREALLOC) != 0) {
        return 0;
      }
      return jpeg_size;
    }
  }
}

}  // namespace sextant::internal
