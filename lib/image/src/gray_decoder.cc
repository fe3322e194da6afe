#include "sextant/image/gray_decoder.h"

#include <fcntl.h>
#include <png.h>
#include <sys/stat.h>
#include <turbojpeg.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

#include <fmt/format.h>

#include <algorithm>
#include <climits>

#include "sextant/core/error.h"
#include "sextant/image/gray.h"
#include "sextant/image/opencv_codecs.h"

namespace sextant {
namespace {

bool OverPixelLimit(std::int64_t width, std::int64_t height) {
  return width * height > kMaxImagePixels;
}

struct PngInput {
  const std::uint8_t* data;
  std::size_t size;
  std::size_t offset;
};

void ReadPngBytes(png_structp png, png_bytep out, png_size_t count) {
  auto* input = static_cast<PngInput*>(png_get_io_ptr(png));
  if (count > input->size - input->offset) png_error(png, "truncated");
  std::memcpy(out, input->data + input->offset, count);
  input->offset += count;
}

// libpng reports through longjmp to the setjmp in DecodePng; warnings would go to stderr.
[[noreturn]] void OnPngError(png_structp png, png_const_charp) { png_longjmp(png, 1); }
void OnPngWarning(png_structp, png_const_charp) {}

// Closes its descriptor on every way out.
struct FileDescriptor {
  explicit FileDescriptor(int descriptor) : fd(descriptor) {}
  ~FileDescriptor() {
    if (fd >= 0) ::close(fd);
  }
  FileDescriptor(const FileDescriptor&) = delete;
  FileDescriptor& operator=(const FileDescriptor&) = delete;
  const int fd;
};

bool IsPng(const std::uint8_t* data, std::size_t size) {
  return size >= 8 && png_sig_cmp(data, 0, 8) == 0;
}
bool IsJpeg(const std::uint8_t* data, std::size_t size) {
  return size >= 3 && data[0] == 0xFF && data[1] == 0xD8;
}

}  // namespace

void GrayDecoder::Arena::Reset() {
  if (wanted_ > block_.size() * sizeof(std::max_align_t)) {
    block_.resize(wanted_ / sizeof(std::max_align_t) + 1);
  }
  used_ = 0;
  wanted_ = 0;
}

void* GrayDecoder::Arena::Allocate(std::size_t size) noexcept {
  const std::size_t units = (size + sizeof(std::max_align_t) - 1) / sizeof(std::max_align_t);
  wanted_ += units * sizeof(std::max_align_t);
  if (used_ + units <= block_.size()) {
    void* pointer = block_.data() + used_;
    used_ += units;
    return pointer;
  }
  return std::malloc(size);  // this once: the next Reset makes room
}

void GrayDecoder::Arena::Free(void* pointer) noexcept {
  const auto* p = static_cast<const std::max_align_t*>(pointer);
  if (p >= block_.data() && p < block_.data() + block_.size()) return;  // freed at Reset
  std::free(pointer);
}

void GrayDecoder::JpegHandleDeleter::operator()(void* handle) const noexcept {
  tjDestroy(static_cast<tjhandle>(handle));
}

GrayDecoder::GrayDecoder() : jpeg_(tjInitDecompress()) {
  if (jpeg_ == nullptr) throw IoError("cannot create a turbojpeg decompressor");
}

void GrayDecoder::RenewJpegHandle() noexcept {
  // Out of memory keeps the old handle: a decoder that may fail beats none.
  if (tjhandle fresh = tjInitDecompress(); fresh != nullptr) jpeg_.reset(fresh);
}

DecodeStatus GrayDecoder::ReadFile(const std::string& path, int width, int height, cv::Mat* gray,
                                   const char** why, cv::Size* size) noexcept {
  const FileDescriptor file(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
  if (file.fd < 0) {
    *why = errno == ENOENT ? "file not found" : "cannot open the file";
    return DecodeStatus::kMissing;
  }
  struct stat info {};
  if (fstat(file.fd, &info) != 0 || !S_ISREG(info.st_mode)) {
    *why = "not a regular file";
    return DecodeStatus::kMissing;
  }
  const auto length = static_cast<std::size_t>(info.st_size);
  if (length == 0) {
    *why = "zero-byte file";
    return DecodeStatus::kCorrupt;
  }
  try {
    if (bytes_.size() < length) bytes_.resize(length);  // grows only: none in steady state
  } catch (const std::bad_alloc&) {
    *why = "out of memory";
    return DecodeStatus::kCorrupt;
  }
  std::size_t done = 0;
  while (done < length) {
    const ssize_t n = ::read(file.fd, bytes_.data() + done, length - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    done += static_cast<std::size_t>(n);
  }
  if (done != length) {
    *why = "short read";
    return DecodeStatus::kCorrupt;
  }
  return Decode(bytes_.data(), length, width, height, gray, why, size);
}

DecodeStatus GrayDecoder::Decode(const std::uint8_t* data, std::size_t size, int width, int height,
                                 cv::Mat* gray, const char** why, cv::Size* image_size) noexcept {
  if (IsJpeg(data, size)) return DecodeJpeg(data, size, width, height, gray, why, image_size);
  if (IsPng(data, size)) return DecodePng(data, size, width, height, gray, why, image_size);
  std::string error;
  OpenCvCodecs* codecs = LoadOpenCvCodecs(&error);
  if (codecs == nullptr) {
    *why = "neither PNG nor JPEG, and the OpenCV codecs plugin cannot be loaded";
    return DecodeStatus::kCorrupt;
  }
  // A fresh output: on some failures imdecode leaves a reused one untouched, which would pass
  // the previous frame off as this one.
  cv::Mat decoded;
  if (!codecs->DecodeGray(data, size, &decoded)) {
    *why = "cannot decode the image";
    return DecodeStatus::kCorrupt;
  }
  *image_size = decoded.size();
  if (width > 0 && (decoded.cols != width || decoded.rows != height)) return DecodeStatus::kSize;
  *gray = decoded;
  return DecodeStatus::kOk;
}

// JPEG straight to grey: libjpeg's luminance, which is also what imread's IMREAD_GRAYSCALE
// gives. Fails on warnings too: a truncated file decodes partly, with a warning.
DecodeStatus GrayDecoder::DecodeJpeg(const std::uint8_t* data, std::size_t size, int width,
                                     int height, cv::Mat* gray, const char** why,
                                     cv::Size* image_size) noexcept {
  auto* jpeg = static_cast<tjhandle>(jpeg_.get());
  int w = 0, h = 0, subsampling = 0, colorspace = 0;
  if (tjDecompressHeader3(jpeg, data, static_cast<unsigned long>(size), &w, &h, &subsampling,
                          &colorspace) != 0) {
    // libjpeg-turbo 2.1 leaves a handle that failed inside the header (a damaged Huffman
    // table) failing every later header too: one bad MJPEG frame would end the stream. A
    // fresh handle, on this error path only.
    RenewJpegHandle();
    *why = "corrupt JPEG header";
    return DecodeStatus::kCorrupt;
  }
  if (w <= 0 || h <= 0) {
    *why = "corrupt JPEG header";
    return DecodeStatus::kCorrupt;
  }
  *image_size = cv::Size(w, h);
  if (OverPixelLimit(w, h)) {
    *why = "over the pixel limit";
    return DecodeStatus::kTooLarge;
  }
  if (width > 0 && (w != width || h != height)) return DecodeStatus::kSize;
  EnsureGray(w, h, gray);
  if (tjDecompress2(jpeg, data, static_cast<unsigned long>(size), gray->data, w,
                    static_cast<int>(gray->step[0]), h, TJPF_GRAY, 0) != 0) {
    RenewJpegHandle();
    *why = "corrupt JPEG data";
    return DecodeStatus::kCorrupt;
  }
  return DecodeStatus::kOk;
}

// PNG as cv::imdecode(IMREAD_ANYCOLOR) reads it (16 bits to 8, alpha dropped, palettes and
// small grey depths expanded), then ToGray: the same pixels as before libpng was used directly.
DecodeStatus GrayDecoder::DecodePng(const std::uint8_t* data, std::size_t size, int width,
                                    int height, cv::Mat* gray, const char** why,
                                    cv::Size* image_size) noexcept {
  png_memory_.Reset();
  png_structp png = png_create_read_struct_2(
      PNG_LIBPNG_VER_STRING, nullptr, OnPngError, OnPngWarning, &png_memory_,
      [](png_structp p, png_alloc_size_t n) -> png_voidp {
        return static_cast<Arena*>(png_get_mem_ptr(p))->Allocate(n);
      },
      [](png_structp p, png_voidp pointer) {
        static_cast<Arena*>(png_get_mem_ptr(p))->Free(pointer);
      });
  png_infop info = png == nullptr ? nullptr : png_create_info_struct(png);
  if (info == nullptr) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    *why = "out of memory";
    return DecodeStatus::kCorrupt;
  }
  PngInput input{data, size, 0};
  // Nothing with a destructor lives between here and the last libpng call: a longjmp skips it.
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    *why = "corrupt PNG data";
    return DecodeStatus::kCorrupt;
  }
  png_set_read_fn(png, &input, ReadPngBytes);
  // libpng's own limit (a million pixels a side) would call an image too large corrupt; the
  // pixel limit below says what is wrong.
  png_set_user_limits(png, PNG_UINT_31_MAX, PNG_UINT_31_MAX);
  png_read_info(png, info);
  png_uint_32 w = 0, h = 0;
  int bit_depth = 0, colour_type = 0;
  png_get_IHDR(png, info, &w, &h, &bit_depth, &colour_type, nullptr, nullptr, nullptr);
  if (w == 0 || h == 0) png_error(png, "size");
  if (OverPixelLimit(w, h)) {
    png_destroy_read_struct(&png, &info, nullptr);
    *image_size = cv::Size(static_cast<int>(std::min<png_uint_32>(w, INT32_MAX)),
                           static_cast<int>(std::min<png_uint_32>(h, INT32_MAX)));
    *why = "over the pixel limit";
    return DecodeStatus::kTooLarge;
  }
  *image_size = cv::Size(static_cast<int>(w), static_cast<int>(h));
  if (width > 0 && (image_size->width != width || image_size->height != height)) {
    png_destroy_read_struct(&png, &info, nullptr);
    return DecodeStatus::kSize;
  }
  png_set_strip_16(png);
  png_set_strip_alpha(png);
  if (colour_type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if (colour_type == PNG_COLOR_TYPE_GRAY && bit_depth < 8) png_set_expand_gray_1_2_4_to_8(png);
  const bool colour = (colour_type & PNG_COLOR_MASK_COLOR) != 0;
  if (colour) png_set_bgr(png);
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  cv::Mat* target = colour ? &colour_ : gray;
  const int type = colour ? CV_8UC3 : CV_8UC1;
  if (target->rows != image_size->height || target->cols != image_size->width ||
      target->type() != type) {
    target->create(image_size->height, image_size->width, type);
  }
  if (png_get_rowbytes(png, info) != static_cast<std::size_t>(target->cols) * target->elemSize()) {
    png_error(png, "layout");
  }
  if (rows_.size() < h) rows_.resize(h);
  for (int y = 0; y < target->rows; ++y) rows_[static_cast<std::size_t>(y)] = target->ptr(y);
  png_read_image(png, rows_.data());
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  if (colour && !ToGray(colour_, gray)) {
    *why = "unsupported pixel layout";
    return DecodeStatus::kCorrupt;
  }
  return DecodeStatus::kOk;
}

cv::Mat ReadGrayImage(const std::filesystem::path& path) {
  GrayDecoder decoder;
  cv::Mat gray;
  const char* why = "";
  cv::Size size;
  const DecodeStatus status = decoder.ReadFile(path.string(), 0, 0, &gray, &why, &size);
  switch (status) {
    case DecodeStatus::kOk:
      return gray;
    case DecodeStatus::kMissing:
      ThrowInputError(path, std::string("image not found (") + why + ")");
    default:
      ThrowInputError(path, DecodeFailureText(status, why, size));
  }
}

std::string DecodeFailureText(DecodeStatus status, const char* why, cv::Size size, int width,
                              int height) {
  switch (status) {
    case DecodeStatus::kOk:
      return "decoded";
    case DecodeStatus::kMissing:
      return std::string("image not found (") + why + ")";
    case DecodeStatus::kSize:
      return fmt::format("the image is {} x {}, expected {} x {}", size.width, size.height, width,
                         height);
    case DecodeStatus::kTooLarge:
      return fmt::format("{} x {} is over the limit of {} pixels", size.width, size.height,
                         kMaxImagePixels);
    case DecodeStatus::kCorrupt:
      break;
  }
  return std::string("cannot decode the image: ") + why;
}

}  // namespace sextant
