#include "sextant/reconstruct/frame_selection.h"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <fstream>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>

#include "sextant/capture/replay.h"
#include "sextant/core/atomic_file.h"
#include "sextant/core/error.h"
#include "sextant/core/progress.h"
#include "sextant/image/gray_decoder.h"
#include "sextant/image/image_files.h"
#include "sextant/image/opencv_codecs.h"

namespace sextant::reconstruct {
namespace {

namespace fs = std::filesystem;

constexpr int kThumbnailWidth = 80;

// One sampled frame of the input: a file to copy, or a video frame to write.
struct Candidate {
  std::string name;
  std::string source;  // file path, or empty for a video frame
  long video_index = -1;
  std::optional<double> timestamp;
};

std::optional<double> NumericStem(const fs::path& file) {
  const std::string stem = file.stem().string();
  double value = 0;
  const auto [end, error] = std::from_chars(stem.data(), stem.data() + stem.size(), value);
  if (error != std::errc() || end != stem.data() + stem.size()) return std::nullopt;
  return value;
}

std::vector<Candidate> FileCandidates(const fs::path& input, int every) {
  std::vector<Candidate> all;
  std::error_code error;
  if (fs::is_directory(input, error)) {
    std::vector<fs::path> files;
    for (fs::directory_iterator it(input, error), end; !error && it != end; it.increment(error)) {
      const fs::path& file = it->path();
      std::error_code ignored;
      if (!file.filename().string().starts_with(".") && IsImageFile(file) &&
          it->is_regular_file(ignored)) {
        files.push_back(file);
      }
    }
    if (error) ThrowInputError(input, "cannot list the folder: " + error.message());
    if (files.empty()) {
      ThrowInputError(input, "the folder has no images (" + ImageExtensionList() + ")");
    }
    std::sort(files.begin(), files.end());
    for (const fs::path& file : files) {
      all.push_back({file.filename().string(), file.string(), -1, NumericStem(file)});
    }
  } else {
    std::ifstream in(input);
    if (!in) ThrowInputError(input, "cannot open the list");
    for (ReplayListEntry& entry : ReadReplayList(in, input.string(), input.parent_path())) {
      all.push_back({fs::path(entry.path).filename().string(), entry.path, -1, entry.time_s});
    }
  }
  std::vector<Candidate> sampled;
  std::set<std::string> names;
  for (std::size_t i = 0; i < all.size(); i += static_cast<std::size_t>(every)) {
    // The model names images by file name alone, so two files may not share one.
    if (!names.insert(all[i].name).second) {
      ThrowInputError(input, "two frames are named " + all[i].name);
    }
    sampled.push_back(std::move(all[i]));
  }
  return sampled;
}

std::unique_ptr<VideoReader> OpenVideo(const fs::path& input) {
  std::string why;
  OpenCvCodecs* codecs = LoadOpenCvCodecs(&why);
  if (codecs == nullptr) ThrowInputError(input, "cannot read videos: " + why);
  std::unique_ptr<VideoReader> video = codecs->OpenVideo(input);
  if (video == nullptr) {
    ThrowInputError(input, "cannot open as a video (unreadable or unknown format)");
  }
  return video;
}

// Reads every `every`-th frame of a video; returns false at the end.
bool NextVideoFrame(VideoReader* video, int every, long* index, cv::Mat* gray) {
  if (*index >= 0) {
    for (int i = 1; i < every; ++i) {
      if (!video->Skip()) return false;
      ++*index;
    }
  }
  if (!video->Read(gray)) return false;
  ++*index;
  return true;
}

// What a frame is measured by: sharpness, and a small blurred copy to compare motion with.
struct Measure {
  double sharpness = 0;
  cv::Mat thumbnail;
};

Measure MeasureFrame(const cv::Mat& gray) {
  Measure m;
  cv::Mat laplacian;
  cv::Laplacian(gray, laplacian, CV_64F);
  cv::Scalar mean, deviation;
  cv::meanStdDev(laplacian, mean, deviation);
  m.sharpness = deviation[0] * deviation[0];
  const int height = std::max(1, gray.rows * kThumbnailWidth / std::max(1, gray.cols));
  cv::resize(gray, m.thumbnail, cv::Size(kThumbnailWidth, height), 0, 0, cv::INTER_AREA);
  cv::GaussianBlur(m.thumbnail, m.thumbnail, cv::Size(3, 3), 0);
  return m;
}

double MeanDifference(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size()) return 255;
  cv::Mat difference;
  cv::absdiff(a, b, difference);
  return cv::mean(difference)[0];
}

void WritePng(const cv::Mat& image, const fs::path& path) {
  std::vector<std::uint8_t> bytes;
  if (!cv::imencode(".png", image, bytes)) throw IoError("cannot encode PNG: " + path.string());
  WriteFileAtomically(path, [&](std::ostream& out) {
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
  });
}

void ResetFolder(const fs::path& dir) {
  std::error_code error;
  fs::remove_all(dir, error);
  if (!error) fs::create_directories(dir, error);
  if (error) throw IoError("cannot empty the folder " + dir.string() + ": " + error.message());
}

}  // namespace

void FrameSelectionOptions::Check() const {
  if (every < 1) throw InputError(fmt::format("every must be >= 1, got {}", every));
  if (!(min_relative_sharpness >= 0 && min_relative_sharpness <= 1)) {
    throw InputError(
        fmt::format("min_relative_sharpness must be in [0, 1], got {}", min_relative_sharpness));
  }
  if (!(min_difference >= 0 && min_difference <= 255)) {
    throw InputError(fmt::format("min_difference must be in [0, 255], got {}", min_difference));
  }
}

FrameSelection SelectFrames(const fs::path& input, const FrameSelectionOptions& options,
                            const fs::path& images_dir, bool show_progress) {
  options.Check();
  std::error_code error;
  if (!fs::exists(input, error)) ThrowInputError(input, "no such file or folder");
  if (!fs::is_directory(input, error) && IsImageFile(input)) {
    ThrowInputError(input, "one image is not a reconstruction: give a folder, a list or a video");
  }
  const bool is_video = !fs::is_directory(input, error) && input.extension() != ".txt";

  // First pass: measure every sampled frame (kept in memory only as a thumbnail).
  FrameSelection selection;
  std::vector<Candidate> candidates;
  std::vector<Measure> measures;
  double fps = 0;
  {
    std::unique_ptr<VideoReader> video;
    std::size_t expected = 0;
    if (is_video) {
      video = OpenVideo(input);
      fps = video->fps();
      const long count = video->frame_count();
      if (count > 0)
        expected = static_cast<std::size_t>((count + options.every - 1) / options.every);
    } else {
      candidates = FileCandidates(input, options.every);
      expected = candidates.size();
    }
    ProgressBar bar("reconstruct: reading frames", expected, show_progress);
    GrayDecoder decoder;
    cv::Mat gray;
    if (is_video) {
      long index = -1;
      while (NextVideoFrame(video.get(), options.every, &index, &gray)) {
        Candidate c;
        c.name = fmt::format("frame_{:06d}.png", index);
        c.video_index = index;
        if (fps > 0) c.timestamp = static_cast<double>(index) / fps;
        candidates.push_back(std::move(c));
        measures.push_back(MeasureFrame(gray));
        bar.Advance();
      }
    } else {
      for (const Candidate& c : candidates) {
        const char* why = nullptr;
        cv::Size size;
        if (decoder.ReadFile(c.source, 0, 0, &gray, &why, &size) == DecodeStatus::kOk) {
          measures.push_back(MeasureFrame(gray));
        } else {
          measures.push_back({-1, {}});  // unreadable: passed over
        }
        bar.Advance();
      }
    }
    bar.Finish();
  }

  std::vector<double> sharpness;
  for (const Measure& m : measures) {
    if (m.sharpness >= 0) sharpness.push_back(m.sharpness);
  }
  selection.read = sharpness.size();
  selection.unreadable = measures.size() - sharpness.size();
  if (sharpness.empty()) ThrowInputError(input, "no frame could be read");
  std::nth_element(sharpness.begin(), sharpness.begin() + sharpness.size() / 2, sharpness.end());
  const double min_sharpness = options.min_relative_sharpness * sharpness[sharpness.size() / 2];

  std::vector<std::size_t> kept;
  const cv::Mat* last = nullptr;
  for (std::size_t i = 0; i < measures.size(); ++i) {
    const Measure& m = measures[i];
    if (m.sharpness < 0) continue;
    if (m.sharpness < min_sharpness) {
      ++selection.blurred;
      continue;
    }
    if (last != nullptr && MeanDifference(*last, m.thumbnail) < options.min_difference) {
      ++selection.redundant;
      continue;
    }
    last = &m.thumbnail;
    kept.push_back(i);
  }
  if (kept.empty()) {
    ThrowInputError(input, fmt::format("no frame left after filtering ({} read, {} blurred)",
                                       selection.read, selection.blurred));
  }

  // Second pass: write the kept frames.
  ResetFolder(images_dir);
  if (is_video) {
    std::unique_ptr<VideoReader> video = OpenVideo(input);
    long index = -1;
    cv::Mat gray;
    std::size_t next = 0;
    while (next < kept.size() && NextVideoFrame(video.get(), options.every, &index, &gray)) {
      if (index != candidates[kept[next]].video_index) continue;
      WritePng(gray, images_dir / candidates[kept[next]].name);
      ++next;
    }
    if (next < kept.size()) ThrowInputError(input, "the video ended early when read again");
  } else {
    for (std::size_t i : kept) {
      fs::copy_file(candidates[i].source, images_dir / candidates[i].name, error);
      if (error) {
        throw IoError("cannot copy " + candidates[i].source + " to " + images_dir.string() + ": " +
                      error.message());
      }
    }
  }
  for (std::size_t i : kept) {
    Candidate& c = candidates[i];
    selection.kept.push_back({c.name, is_video ? fmt::format("frame {}", c.video_index) : c.source,
                              c.timestamp, measures[i].sharpness});
  }
  return selection;
}

void WriteFrameList(const std::vector<SelectedFrame>& frames, const fs::path& path) {
  WriteFileAtomically(path, [&](std::ostream& out) {
    out << "# frames given to COLMAP: name timestamp(s or -) sharpness source\n";
    for (const SelectedFrame& f : frames) {
      out << f.name << ' ' << (f.timestamp ? fmt::format("{:.6f}", *f.timestamp) : "-") << ' '
          << fmt::format("{:.3f}", f.sharpness) << ' ' << f.source << '\n';
    }
  });
}

std::vector<SelectedFrame> ReadFrameList(const fs::path& path) {
  std::ifstream in(path);
  if (!in) ThrowInputError(path, "cannot open the frame list");
  std::vector<SelectedFrame> frames;
  std::string line;
  std::size_t number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    SelectedFrame f;
    std::string timestamp;
    if (!(s >> f.name >> timestamp >> f.sharpness)) {
      ThrowInputError(path, number, "expected: name timestamp sharpness source");
    }
    std::getline(s >> std::ws, f.source);
    if (timestamp != "-") f.timestamp = std::stod(timestamp);
    frames.push_back(std::move(f));
  }
  return frames;
}

}  // namespace sextant::reconstruct
