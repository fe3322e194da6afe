// `sextant map reconstruct`: frames -> COLMAP's feature_extractor, sequential_matcher and
// mapper -> the largest model, optionally aligned -> WORK/model, ready for `sextant map build`.
//
// WORK holds images/ (the selected frames), frames.txt, database.db, sparse/ (COLMAP's models),
// model/ (the result), logs/<stage>.log (COLMAP's output), stages/<stage>.done (resume
// markers), report.json and README.txt.
#pragma once

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "sextant/core/camera.h"
#include "sextant/reconstruct/alignment.h"
#include "sextant/reconstruct/frame_selection.h"
#include "sextant/sfm/model_statistics.h"

namespace sextant::reconstruct {

struct ReconstructOptions {
  std::filesystem::path input;  // video, rgb.txt list or folder of images
  std::filesystem::path work;
  FrameSelectionOptions frames;
  // core's ParseIntrinsics text (any model) in OpenCV's pixel convention; empty: COLMAP
  // estimates them.
  std::string intrinsics;
  bool refine_intrinsics = false;  // given intrinsics are held fixed unless this is set
  std::string colmap = "colmap";   // the program, looked up in PATH
  // "sequential" (each frame with its next `sequential_overlap`; a video's order) or
  // "exhaustive" (every pair: for up to a few hundred frames, or stills in no order).
  std::string matcher = "sequential";
  std::filesystem::path vocab_tree;  // enables the sequential matcher's loop detection
  // Loop detection with a vocabulary tree built from these frames' own features (COLMAP's
  // vocab_tree_builder; Debian ships no tree), when no vocab_tree is given.
  bool loop_closure = false;
  int sequential_overlap = 10;  // neighbours matched per frame
  // "": COLMAP's frame; a TUM trajectory file; or "distance:A,B,METRES".
  std::string scale_from;
  int threads = -1;  // COLMAP's threads (-1 = all cores)
  std::size_t min_registered = 3;
  bool show_progress = true;

  // Throws InputError naming the field.
  void Check() const;
};

struct StageTime {
  std::string stage;
  double seconds = 0;
  bool resumed = false;  // done by an earlier run
};

struct ReconstructReport {
  FrameSelection frames;
  std::size_t frames_given = 0;  // selected frames handed to COLMAP
  std::size_t registered = 0;
  std::size_t models = 0;  // COLMAP's models; the largest is kept
  ModelStatistics statistics;
  std::optional<AlignmentResult> alignment;
  std::vector<StageTime> stages;
  std::filesystem::path model_dir, images_dir;
};

// Runs (or resumes) the whole pipeline. Throws InputError for bad input, a missing COLMAP, a
// failed COLMAP stage (with its log's last lines), or fewer than min_registered images; the
// final outputs (WORK/model, WORK/report.json) are then absent.
ReconstructReport Reconstruct(const ReconstructOptions& options);

}  // namespace sextant::reconstruct
