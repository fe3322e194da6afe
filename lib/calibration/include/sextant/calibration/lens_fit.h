// Which lens model a calibration fits, and the rule that chooses one (`--model auto`).
//
//   pinhole4   OPENCV: k1 k2 p1 p2 (k3 fixed at 0)            cv::calibrateCamera, CALIB_FIX_K3
//   pinhole5   FULL_OPENCV with k3 (k4-k6 fixed at 0)          cv::calibrateCamera
//   rational   FULL_OPENCV, k1-k6 with p1 p2                   CALIB_RATIONAL_MODEL
//   fisheye    OPENCV_FISHEYE, Kannala-Brandt k1-k4            cv::fisheye::calibrate
//
// Every fit's error and uncertainty come from Sextant's own camera model (core/camera.h), so
// that they mean the same for each model: the RMS reprojection error over every corner, and the
// parameters' standard deviations from the Gauss-Newton covariance of all intrinsics and view
// poses (the views' uncertainty marginalised out), scaled by the residuals' variance.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core/types.hpp>

#include "sextant/calibration/board.h"
#include "sextant/core/camera.h"

namespace sextant::calibration {

struct BoardView;

enum class LensModel { kAuto, kPinhole4, kPinhole5, kRational, kFisheye };

std::string_view LensModelName(LensModel model);  // "auto", "pinhole4", ...
std::optional<LensModel> LensModelFromName(std::string_view name);
// The fits `auto` tries, in its order of preference.
std::vector<LensModel> AutoCandidates();

struct LensFit {
  LensModel model = LensModel::kPinhole4;
  bool ok = false;
  std::string failure;  // why no camera came out (OpenCV's message), when !ok
  Camera camera;
  double rms_px = 0;  // over every corner of every view
  std::vector<double> view_rms_px;
  // Standard deviation of each free parameter, by IntrinsicsFields' names.
  std::map<std::string, double> std_dev;
  int free_parameters = 0;  // intrinsics
  double bic = 0;           // ChooseLens's criterion, with the views' 6 terms each
};

// Calibrates `views` (at least 3) of `board` with one model (not kAuto). A model OpenCV cannot
// fit gives ok = false and its message, not an exception. `seed` (a perspective model only):
// OpenCV starts from it instead of from no distortion, its radial map refitted as this
// model's (calibrateCamera's own start, a homography without distortion, does not reach a lens
// of more than about 100 degrees).
LensFit FitLens(LensModel model, const BoardSpec& board, const std::vector<BoardView>& views,
                cv::Size image_size, const Camera* seed = nullptr);

// The rule of `--model auto` (docs/calibration.md), on fits of the same views:
//  1. a fit is determined when its focal lengths' standard deviations are within 1 % and its
//     principal point's within 5 px (a model too rich for the views has far larger ones);
//  2. of the determined fits, the Bayesian information criterion N ln(RSS / N) + K ln N, over
//     the N corner coordinates with K free terms (intrinsics and 6 per view), is lowest for
//     one: a term must lower the squared error by a factor exp(ln N / N), about 8 times the
//     noise's share per term, to be worth having, nested or not, perspective or fisheye;
//  3. the first of pinhole4, pinhole5, fisheye, rational whose criterion is within 10 of the
//     lowest is chosen (a smaller difference is not strong evidence): a pinhole and a fisheye
//     model fit a narrow lens equally, and the pinhole is the one users expect.
struct LensChoice {
  std::size_t index = 0;  // into the fits
  std::string reason;     // the rule as it applied, for the report
};
// Throws InputError when no fit is determined.
LensChoice ChooseLens(const std::vector<LensFit>& fits);

}  // namespace sextant::calibration
