// Camera intrinsics from views of a calibration board: the board found in every sampled frame,
// the sharp and diverse views kept, and OpenCV's calibration on them with the lens model asked
// for, or each of them and the rule of lens_fit.h choosing.
#pragma once

#include <array>
#include <cstddef>
#include <filesystem>
#include <map>
#include <opencv2/core/types.hpp>
#include <string>
#include <vector>

#include "sextant/calibration/board.h"
#include "sextant/calibration/lens_fit.h"
#include "sextant/core/camera.h"

namespace sextant::calibration {

struct CalibrationOptions {
  BoardSpec board;
  int step = 1;         // every step-th frame of the input is read
  int max_frames = 40;  // views that go into calibrateCamera, at most
  int min_views = 8;    // fewer usable views is an error
  // A view whose corners lie this close (mean distance, pixels) to a kept view's adds little.
  double min_motion_px = 10;
  // Views less sharp than this fraction of the median view (variance of the Laplacian over
  // the board) are motion-blurred or out of focus.
  double min_relative_sharpness = 0.3;
  LensModel model = LensModel::kAuto;
  int num_threads = 0;  // board detection; 0: one per core
  bool show_progress = true;

  void Check() const;  // throws InputError naming the field
};

struct SelectionCounts {
  std::size_t blurred = 0;    // below min_relative_sharpness
  std::size_t duplicate = 0;  // within min_motion_px of a kept view
  std::size_t over_cap = 0;   // usable, but beyond max_frames
};

// The views to calibrate from (indices into `views`): the blurred ones and near duplicates out
// (the sharper of two kept), then, when more than max_frames remain, greedily the view that
// covers most image area no kept view covers, and once the image is covered the one farthest
// (mean corner distance) from every kept view.
std::vector<std::size_t> SelectViews(const std::vector<BoardView>& views, cv::Size image_size,
                                     const CalibrationOptions& options, SelectionCounts* counts);

// The fraction of the image inside the outline of at least one of the views' boards.
double CoverageFraction(const std::vector<BoardView>& views, cv::Size image_size);

struct CalibratedView {
  std::string name;
  double rms_px = 0;  // reprojection error of this view's corners
  double sharpness = 0;
  std::size_t corners = 0;
};

struct CalibrationReport {
  BoardSpec board;
  cv::Size image_size;
  std::size_t frames_read = 0, frames_unreadable = 0, frames_with_board = 0;
  SelectionCounts selection;
  double coverage = 0;                     // CoverageFraction of the kept views
  Camera camera;                           // the chosen fit's, the image's size
  double rms_px = 0;                       // over every corner of every kept view
  std::map<std::string, double> std_dev;   // of the free parameters, by IntrinsicsFields' names
  std::vector<CalibratedView> views;       // the kept ones
  LensModel model = LensModel::kPinhole4;  // the one chosen (or asked for)
  std::vector<LensFit> fits;               // every model tried, the chosen one among them
  std::string choice;                      // why it was chosen
};

// The lens model (or, with kAuto, each candidate and the choice) on the views (at least 3),
// filling the camera, errors and uncertainties. Throws InputError when the model asked for
// cannot be fitted, or no candidate can.
void CalibrateViews(const BoardSpec& board, const std::vector<BoardView>& views,
                    cv::Size image_size, LensModel model, CalibrationReport* report);

// The whole calibration of a folder, list or video (FrameReader). Throws InputError naming the
// input: unreadable, no frame showing the board, frames of different sizes, fewer than
// min_views usable views.
CalibrationReport CalibrateFrames(const std::filesystem::path& input,
                                  const CalibrationOptions& options);

}  // namespace sextant::calibration
