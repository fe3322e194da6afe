// `sextant calibrate`: camera intrinsics from a folder, list or video of a printed board.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include "command.h"
#include "sextant/calibration/calibrate.h"
#include "sextant/calibration/writers.h"
#include "sextant/core/intrinsics.h"

namespace sextant::cli {
namespace {

struct CalibrateArguments {
  std::string input, board, out, model = "auto";
  calibration::CalibrationOptions options;
  bool no_progress = false;
};

void PrintReport(const calibration::CalibrationReport& r, const std::string& out) {
  const Camera& c = r.camera;
  fmt::print("{}x{} images, board {}\n", c.width, c.height, r.board.ToString());
  fmt::print(
      "frames: {} read, {} unreadable, {} with the board; {} blurred, {} near duplicates, {} "
      "over --max-frames; {} kept, covering {:.0f} % of the image\n",
      r.frames_read, r.frames_unreadable, r.frames_with_board, r.selection.blurred,
      r.selection.duplicate, r.selection.over_cap, r.views.size(), 100 * r.coverage);
  if (r.fits.size() > 1) {
    fmt::print("lens models (RMS reprojection error, free terms, information criterion):\n");
    for (const calibration::LensFit& f : r.fits) {
      if (f.ok) {
        fmt::print("  {:<9} {:.4f} px  {:>2}  {:.1f}\n", calibration::LensModelName(f.model),
                   f.rms_px, f.free_parameters, f.bic);
      } else {
        fmt::print("  {:<9} failed: {}\n", calibration::LensModelName(f.model), f.failure);
      }
    }
  }
  fmt::print("chosen: {}\n", r.choice);
  fmt::print("RMS reprojection error {:.3f} px ({} model)\n", r.rms_px,
             CameraModelName(IntrinsicsForm(c.model)));
  fmt::print("  {:<3} {:>14} {:>12}\n", "", "value", "std dev");
  const std::map<std::string, double> fields = IntrinsicsFields(c);
  for (const std::string& name : IntrinsicsFieldNames(c)) {
    const auto sd = r.std_dev.find(name);
    const int digits = name[0] == 'f' || name[0] == 'c' ? 3 : 6;  // pixels, or coefficients
    fmt::print("  {:<3} {:>14.{}f} {:>12.{}f}\n", name, fields.at(name), digits,
               sd == r.std_dev.end() ? 0.0 : sd->second, digits);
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
      "Camera intrinsics (pinhole, rational or fisheye lens) from views of a printed chessboard "
      "or ChArUco");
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
  command
      ->add_option("--model", args->model,
                   "lens model: pinhole4 (OPENCV: k1 k2 p1 p2), pinhole5 (+k3), rational "
                   "(FULL_OPENCV k1-k6), fisheye (OPENCV_FISHEYE k1-k4), or auto (default): "
                   "each fitted, chosen by the information criterion (docs/calibration.md)")
      ->check(CLI::IsMember({"auto", "pinhole4", "pinhole5", "rational", "fisheye"}));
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
    options.model = *calibration::LensModelFromName(args->model);
    options.show_progress = !args->no_progress;
    const calibration::CalibrationReport report =
        calibration::CalibrateFrames(args->input, options);
    calibration::WriteCalibration(report, args->out);
    PrintReport(report, args->out);
  });
}

}  // namespace sextant::cli
