// OpenCV's imgcodecs and videoio behind a plugin (libsextant_opencv_codecs.so), loaded on first
// use. Linked directly, they would bring about 240 shared libraries (GDAL, HDF5, FFmpeg,
// GStreamer, cairo, pango...) into every program, sextantd included, whether it replays a video
// or reads a camera.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <string>

namespace sextant {

class VideoReader {
 public:
  virtual ~VideoReader() = default;
  // The next frame in grey; false at the end or on a decoding error. Never throws.
  virtual bool Read(cv::Mat* gray) noexcept = 0;
  // Moves past the next frame without converting it; false at the end.
  virtual bool Skip() noexcept = 0;
  virtual double fps() const = 0;        // the container's claim; 0 when unknown
  virtual long frame_count() const = 0;  // the container's claim; 0 when unknown
};

class OpenCvCodecs {
 public:
  virtual ~OpenCvCodecs() = default;
  // Any format cv::imdecode reads, into grey (ToGray's rule); false when it cannot.
  virtual bool DecodeGray(const std::uint8_t* data, std::size_t size, cv::Mat* gray) noexcept = 0;
  // FFmpeg, else OpenCV's own MJPEG-AVI reader; nullptr when neither opens the file.
  virtual std::unique_ptr<VideoReader> OpenVideo(const std::filesystem::path& path) noexcept = 0;
};

// The plugin, loaded once per process (thread-safe) from $SEXTANT_OPENCV_CODECS when set, else
// <prefix>/<libdir>/sextant/ beside the installed program, else the build tree. nullptr when it
// cannot be found or loaded; *error then says where it was looked for and why it failed.
OpenCvCodecs* LoadOpenCvCodecs(std::string* error);

// The name the plugin exports its instance under (extern "C").
inline constexpr const char* kOpenCvCodecsEntryPoint = "sextant_opencv_codecs";

}  // namespace sextant
