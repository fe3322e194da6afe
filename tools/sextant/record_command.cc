// `sextant record`: frames from a V4L2 camera (or the fake camera) into a TUM-style folder, the
// first step from a camera to a map (docs/your-camera.md).
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include "command.h"
#include "sextant/capture/v4l2.h"
#include "sextant/core/error.h"
#include "sextant/core/progress.h"
#include "sextant/fake_camera/device_string.h"
#include "sextant/record/frame_recorder.h"

namespace sextant::cli {
namespace {

struct RecordArguments {
  V4l2Options v4l2;
  std::string size = "640x480", format = "auto";
  record::FrameRecorderOptions recorder;
  long frames = 0;
  double seconds = 0;
  bool no_progress = false;
};

void ParseSize(const std::string& text, V4l2Options* v4l2) {
  int width = 0, height = 0;
  char tail = 0;
  if (std::sscanf(text.c_str(), "%dx%d%c", &width, &height, &tail) != 2 || width <= 0 ||
      height <= 0) {
    throw InputError(fmt::format("--size '{}': expected WIDTHxHEIGHT, e.g. 640x480", text));
  }
  v4l2->width = width;
  v4l2->height = height;
}

// One line redrawn on a terminal when there is no frame count to make a bar of.
class RecordingLine {
 public:
  explicit RecordingLine(bool enabled) : enabled_(enabled && isatty(STDERR_FILENO)) {}
  ~RecordingLine() {
    if (drawn_) std::fputc('\n', stderr);
  }
  void Update(std::uint64_t frames, double elapsed_s) {
    if (!enabled_ || elapsed_s < next_draw_s_) return;
    next_draw_s_ = elapsed_s + 0.5;
    std::fprintf(stderr, "\rrecord: %llu frames, %.1f s, %.1f fps (Ctrl-C stops)  ",
                 static_cast<unsigned long long>(frames), elapsed_s,
                 elapsed_s > 0 ? static_cast<double>(frames) / elapsed_s : 0.0);
    drawn_ = true;
  }

 private:
  bool enabled_;
  bool drawn_ = false;
  double next_draw_s_ = 0;
};

void Record(const RecordArguments& args) {
  V4l2Options v4l2 = args.v4l2;
  ParseSize(args.size, &v4l2);
  if (!ParseV4l2PixelFormat(args.format, &v4l2.format)) {
    throw InputError(fmt::format("--format '{}': expected auto, GREY, YUYV or MJPEG", args.format));
  }
  v4l2.Check();
  if (args.frames < 0) throw InputError("--frames must be >= 0");
  if (args.seconds < 0) throw InputError("--seconds must be >= 0");

  // The folder first: a name that exists fails before the camera is touched.
  record::FrameRecorder recorder(args.recorder);
  std::unique_ptr<FrameSource> source = OpenV4l2(v4l2, CreateV4l2DeviceFor(v4l2.device));
  spdlog::info("record: {} into {}", source->Describe(), recorder.part_path().string());
  StopOnSignals();

  std::optional<ProgressBar> bar;
  if (args.frames > 0) {
    bar.emplace("record", static_cast<std::size_t>(args.frames), !args.no_progress);
  }
  RecordingLine line(!args.no_progress && args.frames == 0);
  cv::Mat gray;
  FrameStamp stamp;
  const auto start = std::chrono::steady_clock::now();
  auto elapsed_s = [&start] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  std::string ended = "stopped by a signal";
  while (!StopRequested()) {
    if (args.frames > 0 && recorder.frames() >= static_cast<std::uint64_t>(args.frames)) {
      ended = fmt::format("{} frames", args.frames);
      break;
    }
    if (args.seconds > 0 && elapsed_s() >= args.seconds) {
      ended = fmt::format("{} s", args.seconds);
      break;
    }
    const ReadStatus status = source->Read(&gray, &stamp);
    if (status == ReadStatus::kEndOfStream) {
      ended = "the source ended";
      break;
    }
    if (status == ReadStatus::kDeviceLost) {
      spdlog::warn("record: the camera is gone ({}); reopening", source->last_error());
    }
    if (status != ReadStatus::kFrame) continue;
    recorder.Add(gray, stamp);
    if (bar) bar->Advance();
    line.Update(recorder.frames(), elapsed_s());
  }
  if (bar) bar->Finish();
  const double seconds = elapsed_s();
  const SourceCounters counters = source->counters();
  source.reset();  // the camera stops before the folder is renamed
  recorder.Finish();
  fmt::print(
      "recorded {} frames of {}x{} in {:.1f} s ({:.1f} fps; {}) into {}\n"
      "  {} not delivered by the camera (sequence gaps), {} corrupt skipped, camera lost {} "
      "times\n",
      recorder.frames(), v4l2.width, v4l2.height, seconds,
      seconds > 0 ? static_cast<double>(recorder.frames()) / seconds : 0.0, ended,
      args.recorder.out.string(), recorder.sequence_gaps(),
      counters.skipped_corrupt + counters.skipped_size, counters.device_lost);
  fmt::print(
      "next: sextant calibrate --input {0}/rgb.txt ..., or sextant map reconstruct --input "
      "{0}/rgb.txt ...\n",
      args.recorder.out.string());
}

}  // namespace

void RegisterRecordCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<RecordArguments>();
  CLI::App* command = app.add_subcommand(
      "record",
      "Record grey frames from a V4L2 camera into a folder with a TUM-style rgb.txt (for "
      "calibrate, map reconstruct and sextantd --replay)");
  command->add_option("--device", args->v4l2.device,
                      "V4L2 device, or fake:FRAMES?key=value... for the fake camera (default "
                      "/dev/video0)");
  command->add_option("--out", args->recorder.out, "folder to create: OUT/rgb.txt, OUT/rgb/*.png")
      ->required();
  command->add_option("--size", args->size, "WIDTHxHEIGHT the camera must give (default 640x480)");
  command->add_option("--fps", args->v4l2.fps, "frame rate asked of the camera (default 30)");
  command->add_option("--format", args->format, "auto, GREY, YUYV or MJPEG (default auto)");
  command->add_option("--frames", args->frames, "stop after this many frames (0: no limit)");
  command->add_option("--seconds", args->seconds, "stop after this long (0: no limit)");
  command->add_flag("--force", args->recorder.replace, "replace OUT if it exists");
  command->add_option("--png-compression", args->recorder.png_compression,
                      "0-9 (default 1: fast enough for 30 fps)");
  command->add_flag("--no-progress", args->no_progress, "no progress display");
  OnRun(command, exit_code, [args] { Record(*args); });
}

}  // namespace sextant::cli
