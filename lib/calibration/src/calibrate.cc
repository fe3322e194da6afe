#include "sextant/calibration/calibrate.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <thread>

#include "sextant/calibration/frames.h"
#include "sextant/core/error.h"
#include "sextant/core/parallel.h"
#include "sextant/core/progress.h"

namespace sextant::calibration {
namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();
// The coverage greedy stops once a view adds less than this fraction of the image.
constexpr double kMinCoverageGain = 0.005;

std::vector<cv::Point> Outline(const BoardCorners& corners, double scale) {
  std::vector<cv::Point2f> hull;
  cv::convexHull(corners.pixels, hull);
  std::vector<cv::Point> points;
  for (const cv::Point2f& p : hull) {
    points.emplace_back(static_cast<int>(std::lround(p.x * scale)),
                        static_cast<int>(std::lround(p.y * scale)));
  }
  return points;
}

// The board's outline on a grid of `cell`-pixel cells.
cv::Mat OutlineMask(const BoardCorners& corners, cv::Size image_size, int cell) {
  cv::Mat mask = cv::Mat::zeros((image_size.height + cell - 1) / cell,
                                (image_size.width + cell - 1) / cell, CV_8UC1);
  cv::fillConvexPoly(mask, Outline(corners, 1.0 / cell), cv::Scalar(255));
  return mask;
}

double Sharpness(const cv::Mat& gray, const BoardCorners& corners) {
  const std::vector<cv::Point> outline = Outline(corners, 1.0);
  const cv::Rect box = cv::boundingRect(outline) & cv::Rect(0, 0, gray.cols, gray.rows);
  if (box.area() == 0) return 0;
  cv::Mat laplacian;
  cv::Laplacian(gray(box), laplacian, CV_64F);
  cv::Mat mask = cv::Mat::zeros(box.size(), CV_8UC1);
  std::vector<cv::Point> shifted;
  for (const cv::Point& p : outline) shifted.push_back(p - box.tl());
  cv::fillConvexPoly(mask, shifted, cv::Scalar(255));
  cv::Scalar mean, deviation;
  cv::meanStdDev(laplacian, mean, deviation, mask);
  return deviation[0] * deviation[0];
}

// Mean distance between the corners two views share; infinite when they share fewer than half
// of the smaller view's corners (then they are different views whatever their distance).
double MeanCornerDistance(const BoardCorners& a, const BoardCorners& b) {
  std::vector<const cv::Point2f*> by_id;
  for (std::size_t i = 0; i < b.ids.size(); ++i) {
    const auto id = static_cast<std::size_t>(b.ids[i]);
    if (id >= by_id.size()) by_id.resize(id + 1, nullptr);
    by_id[id] = &b.pixels[i];
  }
  double sum = 0;
  std::size_t common = 0;
  for (std::size_t i = 0; i < a.ids.size(); ++i) {
    const auto id = static_cast<std::size_t>(a.ids[i]);
    if (id < by_id.size() && by_id[id] != nullptr) {
      sum += cv::norm(a.pixels[i] - *by_id[id]);
      ++common;
    }
  }
  if (common == 0 || 2 * common < std::min(a.ids.size(), b.ids.size())) return kInfinity;
  return sum / static_cast<double>(common);
}

}  // namespace

void CalibrationOptions::Check() const {
  if (step < 1 || step > 100000) throw InputError("step must be in [1, 100000]");
  if (min_views < 3 || min_views > 10000) throw InputError("min_views must be in [3, 10000]");
  if (max_frames < min_views || max_frames > 10000) {
    throw InputError("max_frames must be in [min_views, 10000]");
  }
  if (!(min_motion_px >= 0 && min_motion_px <= 1000)) {
    throw InputError("min_motion_px must be in [0, 1000]");
  }
  if (!(min_relative_sharpness >= 0 && min_relative_sharpness <= 1)) {
    throw InputError("min_relative_sharpness must be in [0, 1]");
  }
  if (num_threads < 0) throw InputError("num_threads must be >= 0");
}

std::vector<std::size_t> SelectViews(const std::vector<BoardView>& views, cv::Size image_size,
                                     const CalibrationOptions& options, SelectionCounts* counts) {
  *counts = {};
  if (views.empty()) return {};
  std::vector<double> sharpness;
  for (const BoardView& v : views) sharpness.push_back(v.sharpness);
  std::nth_element(sharpness.begin(), sharpness.begin() + sharpness.size() / 2, sharpness.end());
  const double min_sharpness = options.min_relative_sharpness * sharpness[sharpness.size() / 2];

  // Sharpest first, so that of two near duplicates the sharper stays.
  std::vector<std::size_t> order(views.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return views[a].sharpness > views[b].sharpness;
  });
  std::vector<std::size_t> usable;
  for (std::size_t i : order) {
    if (views[i].sharpness < min_sharpness) {
      ++counts->blurred;
      continue;
    }
    const bool duplicate = std::any_of(usable.begin(), usable.end(), [&](std::size_t k) {
      return MeanCornerDistance(views[i].corners, views[k].corners) < options.min_motion_px;
    });
    if (duplicate) {
      ++counts->duplicate;
    } else {
      usable.push_back(i);
    }
  }
  const auto cap = static_cast<std::size_t>(options.max_frames);
  if (usable.size() <= cap) {
    std::sort(usable.begin(), usable.end());
    return usable;
  }

  const int cell = std::max(1, std::min(image_size.width, image_size.height) / 60);
  std::vector<cv::Mat> masks;
  for (std::size_t i : usable) masks.push_back(OutlineMask(views[i].corners, image_size, cell));
  cv::Mat covered = cv::Mat::zeros(masks[0].size(), CV_8UC1), uncovered;
  const double min_gain = kMinCoverageGain * static_cast<double>(covered.total());
  std::vector<bool> taken(usable.size(), false);
  std::vector<double> distance(usable.size(), kInfinity);  // to the nearest chosen view
  std::vector<std::size_t> chosen;
  while (chosen.size() < cap) {
    std::size_t best = usable.size();
    double best_gain = -1;
    cv::bitwise_not(covered, uncovered);
    for (std::size_t j = 0; j < usable.size(); ++j) {
      if (taken[j]) continue;
      const double gain = cv::countNonZero(masks[j] & uncovered);
      if (gain > best_gain) {
        best_gain = gain;
        best = j;
      }
    }
    if (best_gain < min_gain) {  // the image is covered: diversity of the views decides
      double farthest = -1;
      for (std::size_t j = 0; j < usable.size(); ++j) {
        if (!taken[j] && distance[j] > farthest) {
          farthest = distance[j];
          best = j;
        }
      }
    }
    taken[best] = true;
    chosen.push_back(usable[best]);
    covered |= masks[best];
    for (std::size_t j = 0; j < usable.size(); ++j) {
      distance[j] = std::min(
          distance[j], MeanCornerDistance(views[usable[j]].corners, views[usable[best]].corners));
    }
  }
  counts->over_cap = usable.size() - chosen.size();
  std::sort(chosen.begin(), chosen.end());
  return chosen;
}

double CoverageFraction(const std::vector<BoardView>& views, cv::Size image_size) {
  constexpr int kCell = 4;
  cv::Mat covered;
  for (const BoardView& v : views) {
    const cv::Mat mask = OutlineMask(v.corners, image_size, kCell);
    if (covered.empty()) {
      covered = mask;
    } else {
      covered |= mask;
    }
  }
  if (covered.empty()) return 0;
  return cv::countNonZero(covered) / static_cast<double>(covered.total());
}

void CalibrateViews(const BoardSpec& board, const std::vector<BoardView>& views,
                    cv::Size image_size, LensModel model, CalibrationReport* report) {
  if (views.size() < 3) throw InputError("calibration needs at least 3 views");
  report->fits.clear();
  std::size_t chosen = 0;
  if (model == LensModel::kAuto) {
    for (LensModel candidate : AutoCandidates()) {
      report->fits.push_back(FitLens(candidate, board, views, image_size));
    }
    // A wide lens can defeat calibrateCamera's start without distortion: the perspective models
    // start again from the fisheye fit, and the better of the two stays.
    const auto fisheye =
        std::find_if(report->fits.begin(), report->fits.end(),
                     [](const LensFit& f) { return f.model == LensModel::kFisheye && f.ok; });
    if (fisheye != report->fits.end()) {
      const Camera seed = fisheye->camera;
      for (LensFit& f : report->fits) {
        if (f.model == LensModel::kFisheye) continue;
        LensFit seeded = FitLens(f.model, board, views, image_size, &seed);
        if (seeded.ok && (!f.ok || seeded.rms_px < f.rms_px)) f = std::move(seeded);
      }
    }
    const LensChoice choice = ChooseLens(report->fits);
    chosen = choice.index;
    report->choice = choice.reason;
  } else {
    report->fits.push_back(FitLens(model, board, views, image_size));
    if (!report->fits.front().ok) {
      throw InputError(fmt::format("the {} model cannot be fitted to these views: {}",
                                   LensModelName(model), report->fits.front().failure));
    }
    report->choice = fmt::format("{}: asked for (--model)", LensModelName(model));
  }
  const LensFit& fit = report->fits[chosen];
  report->model = fit.model;
  report->camera = fit.camera;
  report->rms_px = fit.rms_px;
  report->std_dev = fit.std_dev;
  report->image_size = image_size;
  report->board = board;
  report->coverage = CoverageFraction(views, image_size);
  report->views.clear();
  for (std::size_t i = 0; i < views.size(); ++i) {
    report->views.push_back(
        {views[i].name, fit.view_rms_px[i], views[i].sharpness, views[i].corners.ids.size()});
  }
}

CalibrationReport CalibrateFrames(const std::filesystem::path& input,
                                  const CalibrationOptions& options) {
  options.Check();
  const std::unique_ptr<FrameReader> reader = FrameReader::Open(input, options.step);
  CalibrationReport report;
  report.board = options.board;
  std::vector<BoardView> views;
  cv::Size size;
  ProgressBar progress("finding the board", reader->expected_frames(), options.show_progress);
  ParallelOptions parallel;
  parallel.num_threads = options.num_threads;
  const unsigned threads = options.num_threads > 0
                               ? static_cast<unsigned>(options.num_threads)
                               : std::max(1u, std::thread::hardware_concurrency());
  // Frames are read in order and searched a batch at a time in parallel, so that a long video
  // never sits in memory whole.
  const std::size_t batch_size = 4 * threads;
  std::vector<cv::Mat> batch(batch_size);
  std::vector<std::string> names(batch_size);
  std::vector<BoardView> found(batch_size);
  std::vector<char> has_board(batch_size);
  bool ended = false;
  while (!ended) {
    std::size_t count = 0;
    while (count < batch_size) {
      const FrameStatus status = reader->Read(&batch[count], &names[count]);
      if (status == FrameStatus::kEnd) {
        ended = true;
        break;
      }
      if (status == FrameStatus::kUnreadable) {
        if (report.frames_unreadable++ < 5)
          spdlog::warn("{}: cannot decode, skipped", names[count]);
        progress.Advance();
        continue;
      }
      ++report.frames_read;
      if (size.empty()) size = batch[count].size();
      if (batch[count].size() != size) {
        ThrowInputError(
            names[count],
            fmt::format("{}x{}, but the first frame is {}x{}: calibrate one camera mode "
                        "at a time",
                        batch[count].cols, batch[count].rows, size.width, size.height));
      }
      ++count;
    }
    ParallelFor(
        count,
        [&](std::size_t i) {
          has_board[i] = DetectBoard(options.board, batch[i], &found[i].corners);
          if (has_board[i]) found[i].sharpness = Sharpness(batch[i], found[i].corners);
        },
        parallel);
    for (std::size_t i = 0; i < count; ++i) {
      if (has_board[i]) {
        found[i].name = names[i];
        views.push_back(std::move(found[i]));
        found[i] = {};
      }
    }
    progress.Advance(count);
  }
  progress.Finish();
  report.frames_with_board = views.size();
  if (report.frames_read == 0) {
    ThrowInputError(
        input, fmt::format("no frame could be decoded ({} unreadable)", report.frames_unreadable));
  }
  if (views.empty()) {
    ThrowInputError(input, fmt::format("the board {} is in none of the {} frames read (a "
                                       "chessboard's COLSxROWS counts inner corners: 9x6 for "
                                       "10x7 squares)",
                                       options.board.ToString(), report.frames_read));
  }
  const std::vector<std::size_t> kept = SelectViews(views, size, options, &report.selection);
  if (kept.size() < static_cast<std::size_t>(options.min_views)) {
    ThrowInputError(
        input,
        fmt::format("only {} usable views of the board ({} frames read, {} with the board, {} "
                    "blurred, {} near duplicates); min_views is {}: show the board from more "
                    "angles and distances",
                    kept.size(), report.frames_read, views.size(), report.selection.blurred,
                    report.selection.duplicate, options.min_views));
  }
  std::vector<BoardView> kept_views;
  for (std::size_t i : kept) kept_views.push_back(std::move(views[i]));
  CalibrateViews(options.board, kept_views, size, options.model, &report);
  return report;
}

}  // namespace sextant::calibration
