// A printed calibration board lying on the desk, seen from many angles through a distorted
// camera: views whose true intrinsics are known exactly, for testing `sextant calibrate`.
//
// The board is a thin box at the table's centre whose top face carries the printed sheet (any
// image: a chessboard, a ChArUco board; margin included), its first row towards world +y and
// its columns along +x, so that a camera looking down with +y up in the image reads it unmirrored.
#pragma once

#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <vector>

#include "sextant/core/camera.h"
#include "sextant/core/rigid3.h"
#include "sextant/synth/scene.h"

namespace sextant::synth {

struct BoardViewsOptions {
  Camera camera;         // any model; distortion is rendered exactly
  cv::Mat sheet;         // the printed sheet, 8-bit grey or BGR, one texel per pixel
  double texel = 0.001;  // metres per sheet pixel
  int views = 24;
  std::uint64_t seed = 1;
  // Camera distance from its look-at point on the board, metres.
  double min_distance = 0.25, max_distance = 0.7;
  int supersample = 2;
  int num_threads = 0;  // 0: one per core
  bool show_progress = true;

  void Check() const;  // throws InputError naming the field
};

// The desk without blocks, and the sheet on a 3 mm board at the table's centre.
Scene BuildBoardScene(const cv::Mat& sheet, double texel);

// Seeded views that see the whole sheet: from 35-80 degrees above the table, any azimuth, a
// random roll, the board's centre at a random pixel (so that boards reach the image's edges and
// corners). Throws InputError when the camera cannot see the whole sheet from the range.
std::vector<Rigid3> BoardViewPoses(const BoardViewsOptions& options);

// The views (BGR), rendered in parallel; *poses receives their cam_from_world when not null.
std::vector<cv::Mat> RenderBoardViews(const BoardViewsOptions& options,
                                      std::vector<Rigid3>* poses = nullptr);

}  // namespace sextant::synth
