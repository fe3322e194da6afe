#include "sextant/record/frame_recorder.h"

#include <fmt/format.h>

#include <cerrno>
#include <cstring>
#include <opencv2/imgcodecs.hpp>
#include <system_error>
#include <utility>

#include "sextant/core/error.h"

namespace sextant::record {
namespace fs = std::filesystem;

void FrameRecorderOptions::Check() const {
  if (out.empty()) throw InputError("record.out: no folder given");
  if (png_compression < 0 || png_compression > 9) {
    throw InputError(fmt::format("record.png_compression: {} is not in 0..9", png_compression));
  }
}

FrameRecorder::FrameRecorder(FrameRecorderOptions options) : options_(std::move(options)) {
  options_.Check();
  fs::path out = options_.out;
  if (!out.has_filename()) out = out.parent_path();  // "room/" names the folder "room"
  options_.out = out;
  std::error_code error;
  if (fs::exists(out, error) && !options_.replace) {
    throw InputError(
        fmt::format("{}: exists; choose another folder or replace it (--force)", out.string()));
  }
  part_ = out;
  part_ += ".part";
  fs::remove_all(part_, error);  // a stale one from a killed recording
  if (!fs::create_directories(part_ / "rgb", error)) {
    throw IoError(fmt::format("{}: cannot create the folder: {}", (part_ / "rgb").string(),
                              error ? error.message() : "already exists"));
  }
  list_.open(part_ / "rgb.txt");
  if (!list_) {
    throw IoError(
        fmt::format("{}: cannot write: {}", (part_ / "rgb.txt").string(), std::strerror(errno)));
  }
  list_ << "# grey frames recorded by sextant record\n# timestamp filename\n";
  png_parameters_ = {cv::IMWRITE_PNG_COMPRESSION, options_.png_compression};
}

FrameRecorder::~FrameRecorder() {
  if (finished_) return;
  list_.close();
  std::error_code ignored;
  fs::remove_all(part_, ignored);
}

void FrameRecorder::Add(const cv::Mat& gray, const FrameStamp& stamp) {
  if (frames_ > 0 && stamp.sequence > last_sequence_ + 1) {
    sequence_gaps_ += stamp.sequence - last_sequence_ - 1;
  }
  last_sequence_ = stamp.sequence;
  // Microseconds, as TUM lists give them; never repeated, so every frame has its own file.
  std::int64_t stamp_us = stamp.capture_realtime_ns / 1000;
  if (stamp_us <= last_stamp_us_) stamp_us = last_stamp_us_ + 1;
  last_stamp_us_ = stamp_us;
  const std::string seconds = fmt::format("{}.{:06d}", stamp_us / 1'000'000, stamp_us % 1'000'000);
  const std::string name = "rgb/" + seconds + ".png";
  const fs::path path = part_ / name;
  bool written = false;
  try {
    written = cv::imwrite(path.string(), gray, png_parameters_);
  } catch (const cv::Exception& e) {
    throw IoError(fmt::format("{}: cannot write: {}", path.string(), e.what()));
  }
  if (!written) throw IoError(fmt::format("{}: cannot write (disk full?)", path.string()));
  list_ << seconds << ' ' << name << '\n';
  if (!list_) throw IoError(fmt::format("{}: cannot write", (part_ / "rgb.txt").string()));
  ++frames_;
}

void FrameRecorder::Finish() {
  if (finished_) return;
  if (frames_ == 0) throw InputError(fmt::format("{}: no frame recorded", options_.out.string()));
  list_.flush();
  list_.close();
  if (list_.fail()) throw IoError(fmt::format("{}: cannot write", (part_ / "rgb.txt").string()));
  std::error_code error;
  fs::path old;
  if (fs::exists(options_.out, error)) {
    // rename() cannot replace a folder that has files: move the old one aside first.
    old = options_.out;
    old += ".old";
    fs::remove_all(old, error);
    fs::rename(options_.out, old, error);
    if (error) {
      throw IoError(fmt::format("{}: cannot replace: {}", options_.out.string(), error.message()));
    }
  }
  fs::rename(part_, options_.out, error);
  if (error) {
    std::error_code ignored;
    if (!old.empty()) fs::rename(old, options_.out, ignored);
    throw IoError(fmt::format("{}: cannot rename {} to it: {}", options_.out.string(),
                              part_.string(), error.message()));
  }
  finished_ = true;
  if (!old.empty()) fs::remove_all(old, error);
}

}  // namespace sextant::record
