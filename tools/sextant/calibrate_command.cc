// `sextant calibrate`: camera intrinsics from a folder, list or video of a printed board.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <filesystem>
#include <memory>
#include <string>

#include "command.h"
#include "sextant/calibration/calibrate.h"
#include "sextant/calibration/writers.h"
#include "sextant/core/intrinsics.h"

namespace sextant::cli {
namespace {

struct CalibrateArguments {
  std::string input, board, out;
  calibration::CalibrationOptions options;
  bool no_progress = false;
};

void PrintReport(const calibration::CalibrationReport& r, const std::string& out) {
  const Camera& c = r.camera;
  const calibration::IntrinsicsUncertainty& u = r.uncertainty;
  fmt::print("{}x{} images, board {}\n", c.width, c.height, r.board.ToString());
  fmt::print(
      "frames: {} read, {} unreadable, {} with the board; {} blurred, {} near duplicates, {} "
      "over --max-frames; {} kept, covering {:.0f} % of the image\n",
      r.frames_read, r.frames_unreadable, r.frames_with_board, r.selection.blurred,
      r.selection.duplicate, r.selection.over_cap, r.views.size(), 100 * r.coverage);
  fmt::print("RMS reprojection error {:.3f} px\n", r.rms_px);
  fmt::print("  {:<3} {:>14} {:>12}\n", "", "value", "std dev");
  for (auto [name, value, deviation] :
       {std::tuple{"fx", c.fx, u.fx}, {"fy", c.fy, u.fy}, {"cx", c.cx, u.cx}, {"cy", c.cy, u.cy}}) {
    fmt::print("  {:<3} {:>14.3f} {:>12.3f}\n", name, value, deviation);
  }
  for (auto [name, value, deviation] :
       {std::tuple{"k1", c.k1, u.k1}, {"k2", c.k2, u.k2}, {"p1", c.p1, u.p1}, {"p2", c.p2, u.p2}}) {
    fmt::print("  {:<3} {:>14.6f} {:>12.6f}\n", name, value, deviation);
  }
  fmt::print("per view (RMS px):");
  for (std::size_t i = 0; i < r.views.size(); ++i) {
    fmt::print("{}{} {:.3f}", i % 4 == 0 ? "\n  " : "   ",
               std::filesystem::path(r.views[i].name).filename().string(), r.views[i].rms_px);
  }
  fmt::print("\n--intrinsics {}\n", FormatIntrinsics(c));
  fmt::print(
      "wrote {0}/intrinsics.yaml (sextantd's intrinsics: section), {0}/intrinsics.txt, "
      "{0}/calibration.json\n",
      out);
}

}  // namespace

void RegisterCalibrateCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<CalibrateArguments>();
  calibration::CalibrationOptions& o = args->options;
  CLI::App* command = app.add_subcommand(
      "calibrate",
      "Camera intrinsics (OPENCV model) from views of a printed chessboard or ChArUco");
  command
      ->add_option("--input", args->input,
                   "folder of images, TUM-style list (rgb.txt) or video of the board")
      ->required();
  command
      ->add_option("--board", args->board,
                   "chessboard:COLSxROWS:SQUARE (inner corners, metres), e.g. "
                   "chessboard:9x6:0.025; or charuco:COLSxROWS:SQUARE:MARKER[:DICT] (squares)")
      ->required();
  command->add_option("--out", args->out, "folder for intrinsics.yaml/.txt, calibration.json")
      ->required();
  command->add_option("--step", o.step, "read every k-th frame (default 1)");
  command->add_option("--max-frames", o.max_frames, "views given to calibrateCamera (default 40)");
  command->add_option("--min-views", o.min_views, "fewer usable views is an error (default 8)");
  command->add_option("--min-motion", o.min_motion_px,
                      "a view whose corners moved less (mean px) from a kept one is a "
                      "near duplicate (default 10)");
  command->add_option("--min-sharpness", o.min_relative_sharpness,
                      "drop views less sharp than this fraction of the median (default 0.3)");
  command->add_option("--threads", o.num_threads, "worker threads (0 = one per core)");
  command->add_flag("--no-progress", args->no_progress, "no progress bar");

  OnRun(command, exit_code, [args] {
    calibration::CalibrationOptions options = args->options;
    options.board = calibration::ParseBoardSpec(args->board);
    options.show_progress = !args->no_progress;
    const calibration::CalibrationReport report =
        calibration::CalibrateFrames(args->input, options);
    calibration::WriteCalibration(report, args->out);
    PrintReport(report, args->out);
  });
}

}  // namespace sextant::cli
