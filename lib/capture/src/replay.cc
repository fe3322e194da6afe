#include "sextant/capture/replay.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "capture_internal.h"
#include "sextant/core/error.h"
#include "sextant/image/gray_decoder.h"
#include "sextant/image/image_files.h"
#include "sextant/image/opencv_codecs.h"
#include "sextant/internal/text_parse.h"

namespace sextant {
namespace {

namespace fs = std::filesystem;
using internal::MonotonicNs;
using internal::SourceStatus;

enum class LoadResult : std::uint8_t { kOk, kMissing, kCorrupt, kSize, kTooLarge, kEnd };

std::string Lower(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return text;
}

// Decodes image files into grey (GrayDecoder), reusing the buffer of the file's bytes.
class ImageLoader {
 public:
  // width, height: the expected size, 0 = any. On failure *why says what (static text) and *got
  // holds the frame's size for kSize.
  LoadResult Load(const std::string& path, int width, int height, cv::Mat* gray, const char** why,
                  cv::Size* got) {
    switch (decoder_.ReadFile(path, width, height, gray, why, got)) {
      case DecodeStatus::kOk:
        return LoadResult::kOk;
      case DecodeStatus::kMissing:
        return LoadResult::kMissing;
      case DecodeStatus::kSize:
        return LoadResult::kSize;
      case DecodeStatus::kTooLarge:
        return LoadResult::kTooLarge;
      case DecodeStatus::kCorrupt:
        break;
    }
    return LoadResult::kCorrupt;
  }

 private:
  GrayDecoder decoder_;
};

struct Entry {
  std::string path;
  double time_s = 0;    // recorded timestamp (lists)
  bool warned = false;  // its skip was logged (once per file, not once per loop)
};

struct Preloaded {
  cv::Mat gray;
  LoadResult result = LoadResult::kOk;
  const char* why = "";
  cv::Size got;
  bool warned = false;
};

}  // namespace

const char* ReplayPacingName(ReplayPacing pacing) {
  switch (pacing) {
    case ReplayPacing::kRecorded:
      return "recorded";
    case ReplayPacing::kFixedRate:
      return "fixed";
    case ReplayPacing::kAsFastAsPossible:
      return "max";
  }
  return "?";
}

namespace {

class ReplaySource final : public FrameSource {
 public:
  explicit ReplaySource(const ReplayOptions& options)
      : options_(options), width_(options.width), height_(options.height), rate_(options.fps) {
    std::error_code error;
    const fs::file_status status = fs::status(options_.path, error);
    if (error || !fs::exists(status)) ThrowInputError(options_.path, "replay path not found");
    if (fs::is_directory(status)) {
      kind_ = Kind::kFolder;
      ListFolder();
    } else if (Lower(options_.path.extension().string()) == ".txt") {
      kind_ = Kind::kList;
      ReadList();
    } else if (IsImageFile(options_.path)) {
      kind_ = Kind::kFolder;
      entries_.push_back({options_.path.string()});
    } else {
      kind_ = Kind::kVideo;
      OpenVideo();
    }
    if (kind_ != Kind::kVideo) {
      if (width_ == 0) ProbeImageSize();
      if (options_.preload) PreloadImages();
      pass_length_ = entries_.size();
    } else if (options_.preload) {
      PreloadVideo();
    }
    if (options_.preload) pass_length_ = preloaded_.size();
    if (kind_ == Kind::kList && entries_.size() > 1) {
      const double span = entries_.back().time_s - entries_.front().time_s;
      pass_duration_s_ = span + span / static_cast<double>(entries_.size() - 1);
    } else if (kind_ == Kind::kList) {
      pass_duration_s_ = 1.0 / options_.fps;
    }
    const double fps = nominal_fps();
    period_ns_ = fps > 0 ? static_cast<std::int64_t>(1e9 / fps) : 0;
    status_.set_state(SourceState::kStreaming);
  }

  ReadStatus Read(cv::Mat* gray, FrameStamp* stamp) override {
    if (ended_) return ReadStatus::kEndOfStream;
    if (start_ns_ == 0) start_ns_ = MonotonicNs();
    for (;;) {
      if (pass_length_known() && position_ >= pass_length_) {
        if (!EndPass()) return ReadStatus::kEndOfStream;
        continue;
      }
      const std::int64_t due_ns = start_ns_ + DueOffsetNs();
      std::int64_t now_ns = MonotonicNs();
      const bool paced = options_.pacing != ReplayPacing::kAsFastAsPossible;
      if (paced && now_ns < due_ns) {
        internal::SleepUntilMonotonic(std::min(due_ns, now_ns + internal::kMaxWaitNs));
        now_ns = MonotonicNs();
        if (now_ns < due_ns) return ReadStatus::kNoFrame;
      }
      if (paced && options_.drop_late && now_ns - due_ns > period_ns_) {
        if (!PassOver()) return ReadStatus::kEndOfStream;
        continue;
      }
      const char* why = "";
      cv::Size got;
      bool* warned = nullptr;
      LoadResult result = LoadResult::kCorrupt;
      try {
        result = LoadCurrent(gray, &why, &got, &warned);
      } catch (const std::exception&) {  // Read never throws: an odd file is a skipped frame
        why = "the decoder threw";
      }
      if (result == LoadResult::kEnd) {
        if (!EndPass()) return ReadStatus::kEndOfStream;
        continue;
      }
      const double source_time_s = SourceTime();
      const std::size_t position = position_;
      ++position_;
      ++index_;
      if (result != LoadResult::kOk) return Skip(result, position, why, got, warned);
      stamp->sequence = index_ - 1;
      stamp->capture_monotonic_ns = paced ? due_ns : now_ns;
      stamp->capture_realtime_ns = internal::RealtimeFromMonotonic(stamp->capture_monotonic_ns);
      stamp->source_time_s = source_time_s;
      ++delivered_in_pass_;
      SourceStatus::Bump(status_.frames);
      return ReadStatus::kFrame;
    }
  }

  int width() const override { return width_; }
  int height() const override { return height_; }
  double nominal_fps() const override {
    switch (options_.pacing) {
      case ReplayPacing::kAsFastAsPossible:
        return 0;
      case ReplayPacing::kFixedRate:
        return options_.fps;
      case ReplayPacing::kRecorded:
        if (kind_ != Kind::kList) return rate_;
        if (entries_.size() < 2 || !(pass_duration_s_ > 0)) return 0;
        return static_cast<double>(entries_.size()) / pass_duration_s_;
    }
    return 0;
  }
  std::string Describe() const override {
    const std::string pacing =
        options_.pacing == ReplayPacing::kAsFastAsPossible
            ? "as fast as possible"
            : fmt::format("{} pacing {:g} fps", ReplayPacingName(options_.pacing), nominal_fps());
    const char* kind = kind_ == Kind::kFolder ? "folder" : kind_ == Kind::kList ? "list" : "video";
    const std::string frames = pass_length_known() ? std::to_string(pass_length_)
                                                   : fmt::format("about {}", video_frame_count_);
    return fmt::format("replay {} {} ({} frames {}x{}, {}{}{})", kind, options_.path.string(),
                       frames, width_, height_, pacing, options_.loop ? ", loop" : "",
                       options_.preload ? ", preloaded" : "");
  }
  SourceCounters counters() const override { return status_.Snapshot(); }
  SourceState state() const override { return status_.state(); }
  std::string last_error() const override { return status_.error(); }

 private:
  enum class Kind : std::uint8_t { kFolder, kList, kVideo };

  bool pass_length_known() const {
    return kind_ != Kind::kVideo || options_.preload || video_pass_counted_;
  }

  void ListFolder() {
    std::error_code error;
    for (fs::directory_iterator it(options_.path, error), end; !error && it != end;
         it.increment(error)) {
      const fs::path& file = it->path();
      if (file.filename().string().starts_with(".") || !IsImageFile(file)) continue;
      std::error_code ignored;
      if (!it->is_regular_file(ignored)) continue;
      entries_.push_back({file.string()});
    }
    if (error) ThrowInputError(options_.path, "cannot list the folder: " + error.message());
    if (entries_.empty()) {
      ThrowInputError(options_.path, "the folder has no images (" + ImageExtensionList() + ")");
    }
    std::sort(entries_.begin(), entries_.end(),
              [](const Entry& a, const Entry& b) { return a.path < b.path; });
  }

  void ReadList() {
    std::ifstream in(options_.path);
    if (!in) ThrowInputError(options_.path, "cannot open the list");
    for (ReplayListEntry& entry :
         ReadReplayList(in, options_.path.string(), options_.path.parent_path())) {
      entries_.push_back({std::move(entry.path), entry.time_s});
    }
  }

  void ProbeImageSize() {
    cv::Mat gray;
    for (const Entry& entry : entries_) {
      const char* why = "";
      cv::Size got;
      if (loader_.Load(entry.path, 0, 0, &gray, &why, &got) == LoadResult::kOk) {
        width_ = gray.cols;
        height_ = gray.rows;
        return;
      }
    }
    std::string plugin;
    LoadOpenCvCodecs(&plugin);  // empty when it loaded: then the files are at fault
    ThrowInputError(options_.path,
                    fmt::format("none of the {} images can be read and decoded{}{}",
                                entries_.size(), plugin.empty() ? "" : "; ", plugin));
  }

  void PreloadImages() {
    preloaded_.resize(entries_.size());
    for (std::size_t i = 0; i < entries_.size(); ++i) {
      Preloaded& frame = preloaded_[i];
      frame.result =
          loader_.Load(entries_[i].path, width_, height_, &frame.gray, &frame.why, &frame.got);
    }
  }

  void OpenVideo() {
    std::string error;
    OpenCvCodecs* codecs = LoadOpenCvCodecs(&error);
    if (codecs == nullptr) {
      ThrowInputError(options_.path,
                      "not a folder, an image or a .txt list, and videos need " + error);
    }
    video_ = codecs->OpenVideo(options_.path);
    if (video_ == nullptr) {
      ThrowInputError(options_.path,
                      "cannot open as a video (nor is it a folder, an image or a .txt list)");
    }
    const double fps = video_->fps();
    rate_ = std::isfinite(fps) && fps > 0 && fps < 10000 ? fps : options_.fps;
    video_frame_count_ = video_->frame_count();
    cv::Mat gray;
    if (!video_->Read(&gray)) ThrowInputError(options_.path, "the video has no decodable frame");
    if (width_ == 0) {
      width_ = gray.cols;
      height_ = gray.rows;
    }
    // Back to the first frame: reopening is the one rewind every backend supports.
    video_ = codecs->OpenVideo(options_.path);
    if (video_ == nullptr) ThrowInputError(options_.path, "cannot reopen the video");
  }

  bool ReadVideoFrame(cv::Mat* gray) { return video_->Read(gray); }

  void PreloadVideo() {
    for (;;) {
      Preloaded frame;
      if (!ReadVideoFrame(&frame.gray)) break;
      frame.got = frame.gray.size();
      if (frame.gray.cols != width_ || frame.gray.rows != height_) {
        frame.result = LoadResult::kSize;
        frame.gray.release();
      }
      preloaded_.push_back(std::move(frame));
    }
    video_.reset();
  }

  LoadResult LoadCurrent(cv::Mat* gray, const char** why, cv::Size* got, bool** warned) {
    if (options_.preload) {
      Preloaded& frame = preloaded_[position_];
      *why = frame.why;
      *got = frame.got;
      *warned = kind_ == Kind::kVideo ? &frame.warned : &entries_[position_].warned;
      if (frame.result == LoadResult::kOk) frame.gray.copyTo(*gray);
      return frame.result;
    }
    if (kind_ != Kind::kVideo) {
      *warned = &entries_[position_].warned;
      return loader_.Load(entries_[position_].path, width_, height_, gray, why, got);
    }
    *warned = nullptr;
    if (!video_->Read(gray)) return LoadResult::kEnd;
    *got = gray->size();
    if (gray->cols != width_ || gray->rows != height_) return LoadResult::kSize;
    return LoadResult::kOk;
  }

  // Moves past the current frame without decoding it (a video must still grab it), counted as
  // late. False when the stream ends here.
  bool PassOver() {
    if (kind_ == Kind::kVideo && !options_.preload) {
      if (!video_->Skip()) return EndPass();
    }
    ++position_;
    ++index_;
    SourceStatus::Bump(status_.skipped_late);
    return true;
  }

  // False when the stream ends here.
  bool EndPass() {
    const auto end = [this](std::string error) {
      ended_ = true;
      status_.set_state(SourceState::kEnded);
      if (!error.empty()) {
        spdlog::error("replay: {}", error);
        status_.SetError(std::move(error));
      }
      return false;
    };
    if (!options_.loop) return end({});
    if (delivered_in_pass_ == 0) {
      return end(fmt::format("{}: no frame could be delivered in a whole pass; stopping",
                             options_.path.string()));
    }
    if (kind_ == Kind::kVideo && !options_.preload) {
      if (!video_pass_counted_) {
        pass_length_ = position_;
        video_pass_counted_ = true;
      }
      video_ = LoadOpenCvCodecs(nullptr)->OpenVideo(options_.path);  // loaded at open
      if (video_ == nullptr) {
        return end(options_.path.string() + ": cannot reopen the video to loop");
      }
    }
    ++loops_;
    SourceStatus::Bump(status_.loops);
    position_ = 0;
    delivered_in_pass_ = 0;
    return true;
  }

  double IndexRate() const {
    return options_.pacing == ReplayPacing::kFixedRate ? options_.fps : rate_;
  }

  // When the current frame is due, after the first Read.
  std::int64_t DueOffsetNs() const {
    double offset_s = 0;
    if (options_.pacing == ReplayPacing::kRecorded && kind_ == Kind::kList) {
      offset_s = static_cast<double>(loops_) * pass_duration_s_ + entries_[position_].time_s -
                 entries_.front().time_s;
    } else {
      offset_s = static_cast<double>(index_) / IndexRate();
    }
    return static_cast<std::int64_t>(std::llround(offset_s * 1e9));
  }

  double SourceTime() const {
    if (kind_ == Kind::kList) {
      return entries_[position_].time_s + static_cast<double>(loops_) * pass_duration_s_;
    }
    return static_cast<double>(index_) / rate_;
  }

  ReadStatus Skip(LoadResult result, std::size_t position, const char* why, cv::Size got,
                  bool* warned) {
    switch (result) {
      case LoadResult::kMissing:
        SourceStatus::Bump(status_.skipped_missing);
        break;
      case LoadResult::kSize:
        SourceStatus::Bump(status_.skipped_size);
        break;
      default:
        SourceStatus::Bump(status_.skipped_corrupt);
        break;
    }
    if (warned == nullptr || !*warned) {
      if (warned != nullptr) *warned = true;
      const std::string name = kind_ == Kind::kVideo
                                   ? fmt::format("{} frame {}", options_.path.string(), position)
                                   : entries_[position].path;
      std::string message = result == LoadResult::kSize
                                ? fmt::format("{}: skipped: {}x{} instead of {}x{}", name,
                                              got.width, got.height, width_, height_)
                            : result == LoadResult::kTooLarge
                                ? fmt::format("{}: skipped: {}", name,
                                              DecodeFailureText(DecodeStatus::kTooLarge, why, got))
                                : fmt::format("{}: skipped: {}", name, why);
      spdlog::warn("replay: {}", message);
      status_.SetError(std::move(message));
    }
    return ReadStatus::kSkipped;
  }

  const ReplayOptions options_;
  Kind kind_ = Kind::kFolder;
  int width_ = 0, height_ = 0;
  double rate_ = 30;  // frames per second of index-paced kinds (folder: fps, video: its own)
  std::vector<Entry> entries_;
  std::vector<Preloaded> preloaded_;
  ImageLoader loader_;
  std::unique_ptr<VideoReader> video_;
  long video_frame_count_ = 0;  // the container's claim, for Describe
  bool video_pass_counted_ = false;
  std::size_t pass_length_ = 0;
  double pass_duration_s_ = 0;  // lists: recorded span plus one mean frame period
  std::int64_t period_ns_ = 0;  // the nominal frame period: how late a frame may be (drop_late)

  std::int64_t start_ns_ = 0;  // the replay clock starts at the first Read
  std::size_t position_ = 0;   // in the pass
  std::uint64_t index_ = 0;    // since open, across loops: sequence and index pacing
  std::uint64_t loops_ = 0;
  std::uint64_t delivered_in_pass_ = 0;
  bool ended_ = false;
  SourceStatus status_;
};

}  // namespace

void ReplayOptions::Check() const {
  if (path.empty()) throw InputError("path is empty");
  if (!(std::isfinite(fps) && fps > 0 && fps <= 10000)) {
    throw InputError(fmt::format("fps must be in (0, 10000], got {}", fps));
  }
  if (width < 0 || height < 0 || width > 1 << 15 || height > 1 << 15) {
    throw InputError(
        fmt::format("width and height must be in [0, 32768], got {}x{}", width, height));
  }
  if ((width == 0) != (height == 0)) {
    throw InputError("width and height must both be 0 or both be set");
  }
}

std::unique_ptr<FrameSource> OpenReplay(const ReplayOptions& options) {
  options.Check();
  return std::make_unique<ReplaySource>(options);
}

std::vector<ReplayListEntry> ReadReplayList(std::istream& in, const std::string& name,
                                            const fs::path& folder) {
  internal::LineReader reader(in, name);
  std::vector<ReplayListEntry> entries;
  std::string_view line;
  double previous = -std::numeric_limits<double>::infinity();
  while (reader.NextData(&line)) {
    internal::Fields fields(reader, line);
    const double time_s = fields.Double("a timestamp in seconds");
    const std::string_view file = fields.Token("an image file name after the timestamp");
    fields.ExpectEnd("the file name (expected \"timestamp filename\")");
    if (time_s < previous) {
      reader.Fail(fmt::format("timestamp {} is before the previous line's {}", time_s, previous));
    }
    previous = time_s;
    entries.push_back({(folder / fs::path(file)).string(), time_s});
  }
  if (entries.empty()) ThrowInputError(name, "the list has no frames");
  return entries;
}

bool ParseReplayPacing(const std::string& text, ReplayPacing* pacing) {
  for (const ReplayPacing candidate :
       {ReplayPacing::kRecorded, ReplayPacing::kFixedRate, ReplayPacing::kAsFastAsPossible}) {
    if (text == ReplayPacingName(candidate)) {
      *pacing = candidate;
      return true;
    }
  }
  return false;
}

}  // namespace sextant
