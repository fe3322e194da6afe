// The frames a reconstruction starts from: every n-th frame of a video, a TUM-style list
// (rgb.txt) or a folder of images, without the blurred ones and those that barely moved.
#pragma once

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace sextant::reconstruct {

struct FrameSelectionOptions {
  int every = 1;  // take every n-th frame
  // Blurred: the variance of the Laplacian is under this fraction of the median's.
  double min_relative_sharpness = 0.3;
  // Redundant: the mean absolute grey difference (0-255) to the last kept frame, on an 80 px
  // wide copy, is under this. 0 keeps every sharp frame.
  double min_difference = 1.0;

  // Throws InputError naming the field.
  void Check() const;
};

struct SelectedFrame {
  std::string name;                 // file name under the images folder
  std::string source;               // the input file, or "frame N" of a video
  std::optional<double> timestamp;  // seconds: the list's, the video's, or a numeric file name
  double sharpness = 0;             // variance of the Laplacian
};

struct FrameSelection {
  std::size_t read = 0;  // sampled frames decoded
  std::size_t unreadable = 0;
  std::size_t blurred = 0;
  std::size_t redundant = 0;
  std::vector<SelectedFrame> kept;
};

// Reads `input` and writes the kept frames into `images_dir` (emptied first): files are copied
// as they are, video frames written as PNG. Throws InputError for an input that cannot be
// read and when no frame is left.
FrameSelection SelectFrames(const std::filesystem::path& input,
                            const FrameSelectionOptions& options,
                            const std::filesystem::path& images_dir, bool show_progress);

// frames.txt: "name timestamp source" lines (timestamp "-" when unknown), and back.
void WriteFrameList(const std::vector<SelectedFrame>& frames, const std::filesystem::path& path);
std::vector<SelectedFrame> ReadFrameList(const std::filesystem::path& path);

}  // namespace sextant::reconstruct
