// Decodes image files into 8-bit grey without OpenCV's imgcodecs in the process: PNG with
// libpng and JPEG with libturbojpeg, in the process itself; the other formats through the OpenCV
// codecs plugin (opencv_codecs.h), loaded the first time one is met.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

namespace sextant {

enum class DecodeStatus : std::uint8_t {
  kOk,
  kMissing,   // no such file, not a regular file, cannot open
  kCorrupt,   // unreadable or undecodable bytes, an unsupported layout, no plugin
  kSize,      // decodable, but not the expected size
  kTooLarge,  // the header asks for more than kMaxImagePixels
};

// The most pixels an image may have: a 256 MiB grey frame. A larger header is refused before
// anything is allocated (a 1.5 MB PNG can ask for 40000 x 40000).
inline constexpr std::int64_t kMaxImagePixels = std::int64_t{1} << 28;

// What a failed decode means, for a person: `why` and `size` as ReadFile or Decode left them;
// width and height the size that was expected (0: any). "40000 x 40000 is over the limit of
// 268435456 pixels" for kTooLarge.
std::string DecodeFailureText(DecodeStatus status, const char* why, cv::Size size, int width = 0,
                              int height = 0);

class GrayDecoder {
 public:
  GrayDecoder();  // throws IoError when turbojpeg cannot make a decompressor
  GrayDecoder(const GrayDecoder&) = delete;
  GrayDecoder& operator=(const GrayDecoder&) = delete;

  // Reads the file into a buffer kept between calls, then decodes it. width, height: the
  // expected size (0: any). On failure *why says what (static text); *size is the image's size
  // when its header could be read. Never throws.
  DecodeStatus ReadFile(const std::string& path, int width, int height, cv::Mat* gray,
                        const char** why, cv::Size* size) noexcept;
  // The same for bytes in memory.
  DecodeStatus Decode(const std::uint8_t* data, std::size_t size, int width, int height,
                      cv::Mat* gray, const char** why, cv::Size* image_size) noexcept;
  // Bytes that must be a JPEG (an MJPEG camera's frame): never goes to the plugin.
  DecodeStatus DecodeJpeg(const std::uint8_t* data, std::size_t size, int width, int height,
                          cv::Mat* gray, const char** why, cv::Size* image_size) noexcept;

 private:
  DecodeStatus DecodePng(const std::uint8_t* data, std::size_t size, int width, int height,
                         cv::Mat* gray, const char** why, cv::Size* image_size) noexcept;

  // libpng's memory: a block reused by every decode, so that PNG frames of a size seen before
  // allocate nothing (libpng creates its structures and zlib state anew for each image).
  class Arena {
   public:
    void Reset();  // before a decode: grows the block when the last one overflowed it
    void* Allocate(std::size_t size) noexcept;
    void Free(void* pointer) noexcept;

   private:
    std::vector<std::max_align_t> block_;
    std::size_t used_ = 0, wanted_ = 0;
  };

  struct JpegHandleDeleter {
    void operator()(void* handle) const noexcept;
  };
  // A new turbojpeg handle after a failed decode (gray_decoder.cc says why).
  void RenewJpegHandle() noexcept;
  std::unique_ptr<void, JpegHandleDeleter> jpeg_;  // tjhandle
  Arena png_memory_;
  std::vector<std::uint8_t> bytes_;
  std::vector<std::uint8_t*> rows_;  // libpng's row pointers
  cv::Mat colour_;                   // a colour PNG before ToGray
};

// The image at `path` in grey. Throws InputError naming the file when it is missing or cannot
// be decoded.
cv::Mat ReadGrayImage(const std::filesystem::path& path);

}  // namespace sextant
