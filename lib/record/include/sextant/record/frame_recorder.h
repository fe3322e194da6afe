// Records frames as a TUM-style folder (DIR/rgb.txt and DIR/rgb/<stamp>.png), the form that
// `sextantd --replay`, `sextant calibrate` and `sextant map reconstruct` read. The frames go
// into DIR.part and the folder is renamed to DIR by Finish(), so a failed or interrupted
// recording never appears under the final name. Not on the per-frame path of the tracker: PNG
// encoding allocates.
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <opencv2/core/mat.hpp>
#include <vector>

#include "sextant/capture/frame_source.h"

namespace sextant::record {

struct FrameRecorderOptions {
  std::filesystem::path out;  // the folder to create
  bool replace = false;       // an existing `out` is replaced (only once Finish() succeeds)
  int png_compression = 1;    // 0-9: 1 keeps up with 30 fps at 640x480 on one core

  void Check() const;  // throws InputError naming the bad field (record.<field>)
};

class FrameRecorder {
 public:
  // Creates out.part (removing a stale one). Throws InputError when `out` exists and
  // !replace, IoError when the folder cannot be made.
  explicit FrameRecorder(FrameRecorderOptions options);
  ~FrameRecorder();  // without Finish(): removes out.part
  FrameRecorder(const FrameRecorder&) = delete;
  FrameRecorder& operator=(const FrameRecorder&) = delete;

  // Writes one frame, named by its realtime stamp (TUM's convention). Throws IoError (disk
  // full, permission) naming the file; the recording can then only be abandoned.
  void Add(const cv::Mat& gray, const FrameStamp& stamp);
  // Flushes rgb.txt and renames the folder to `out`. Throws IoError; at least one frame needed
  // (InputError otherwise).
  void Finish();

  std::uint64_t frames() const { return frames_; }
  // Frames the source numbered but never delivered (gaps in FrameStamp::sequence).
  std::uint64_t sequence_gaps() const { return sequence_gaps_; }
  const std::filesystem::path& part_path() const { return part_; }

 private:
  FrameRecorderOptions options_;
  std::filesystem::path part_;
  std::ofstream list_;
  std::vector<int> png_parameters_;
  std::uint64_t frames_ = 0, sequence_gaps_ = 0, last_sequence_ = 0;
  std::int64_t last_stamp_us_ = -1;
  bool finished_ = false;
};

}  // namespace sextant::record
