// `sextant map reconstruct`: a COLMAP model from a video, list or folder of frames, through
// Debian's colmap; then the map from it, with `--map` or `sextant map build`.
#include <fmt/format.h>

#include <cmath>
#include <memory>
#include <string>

#include "command.h"
#include "sextant/map_builder/map_build.h"
#include "sextant/reconstruct/reconstruct.h"

namespace sextant::cli {
namespace {

void PrintReport(const reconstruct::ReconstructReport& r, const std::string& map) {
  const reconstruct::FrameSelection& f = r.frames;
  fmt::print("frames: {} read, {} unreadable, {} blurred, {} redundant, {} given to COLMAP\n",
             f.read, f.unreadable, f.blurred, f.redundant, r.frames_given);
  const ModelStatistics& s = r.statistics;
  fmt::print(
      "model: {} of {} frames registered ({:.0f} %), {} points, mean track length {:.2f}, "
      "mean reprojection error {:.3f} px (median {:.3f}); largest of {} model(s)\n",
      r.registered, r.frames_given,
      100.0 * static_cast<double>(r.registered) / static_cast<double>(r.frames_given), s.points,
      s.track_length_mean, s.reprojection_mean_px, s.reprojection_median_px, r.models);
  fmt::print("time:");
  for (const reconstruct::StageTime& t : r.stages) {
    fmt::print(" {} {:.1f} s{}", t.stage, t.seconds, t.resumed ? " (earlier run)" : "");
  }
  fmt::print("\n");
  if (r.alignment && r.alignment->matched == 2) {
    fmt::print("frame: scaled by {}: scale {:.6g} (origin and orientation are COLMAP's)\n",
               r.alignment->method, r.alignment->scale);
  } else if (r.alignment) {
    fmt::print(
        "frame: aligned by {}: scale {:.6g}, camera centres {:.4f} m RMS ({:.4f} m max), "
        "orientations {:.3f} deg RMS ({:.3f} deg max) from the given ones over {} images\n",
        r.alignment->method, r.alignment->scale, r.alignment->rms_residual_m,
        r.alignment->max_residual_m, r.alignment->rms_residual_deg, r.alignment->max_residual_deg,
        r.alignment->matched);
    const reconstruct::AlignmentResult& a = *r.alignment;
    if (a.turn_pairs > 0) {
      fmt::print(
          "turns: the model's pan and tilt {:.3f}x, roll {:.3f}x the given ones' ({} pairs)\n",
          a.pan_tilt_scale, a.roll_scale, a.turn_pairs);
      // A focal length off by p per cent scales pan and tilt by about p per cent, not roll.
      if (std::abs(a.pan_tilt_scale - 1) > 0.03 &&
          std::abs(a.pan_tilt_scale - a.roll_scale) > 0.03) {
        fmt::print(
            "NOTE pan and tilt differ from the given poses by {:+.1f} % and roll does not: one of "
            "the two focal lengths is off (the --intrinsics given, or that of the camera the poses "
            "came from), and no alignment removes that; calibrate (sextant calibrate), or check "
            "the poses' source\n",
            100 * (a.pan_tilt_scale - 1));
      }
    }
  } else {
    fmt::print(
        "frame: NOTE COLMAP's arbitrary frame (unknown scale and orientation; not metres); "
        "--scale-from fixes it\n");
  }
  const std::filesystem::path work = r.model_dir.parent_path();
  if (!map.empty()) {
    fmt::print("wrote {}, {}/report.json; building {}\n", r.model_dir.string(), work.string(), map);
    return;
  }
  fmt::print(
      "wrote {}, {}/report.json; next (or --map):\n  sextant map build --sfm {} --images {} "
      "--out map.smap\n",
      r.model_dir.string(), work.string(), r.model_dir.string(), r.images_dir.string());
}

}  // namespace

void RegisterReconstructCommand(CLI::App* map, int* exit_code) {
  auto o = std::make_shared<reconstruct::ReconstructOptions>();
  auto input = std::make_shared<std::string>();
  auto work = std::make_shared<std::string>();
  auto vocab = std::make_shared<std::string>();
  auto no_progress = std::make_shared<bool>(false);
  auto map_out = std::make_shared<std::string>();
  CLI::App* command = map->add_subcommand(
      "reconstruct",
      "A COLMAP model from a video, rgb.txt list or folder of images (runs Debian's colmap)");
  command->add_option("--input", *input, "video, TUM-style list (rgb.txt) or folder of images")
      ->required();
  command->add_option("--work", *work, "work folder (resumable); the model goes to WORK/model")
      ->required();
  command->add_option("--every", o->frames.every, "take every n-th frame (default 1)");
  command->add_option("--min-sharpness", o->frames.min_relative_sharpness,
                      "drop frames less sharp (variance of the Laplacian) than this fraction of "
                      "the median (default 0.3)");
  command->add_option("--min-difference", o->frames.min_difference,
                      "drop frames that differ from the last kept one by less than this mean "
                      "grey level (0-255, on an 80 px copy; default 1; 0 keeps all)");
  command->add_option("--intrinsics", o->intrinsics,
                      "fx,fy,cx,cy[,k1,k2,p1,p2[,k3[,k4,k5,k6]]] or MODEL:params in OpenCV pixels "
                      "(sextant calibrate prints "
                      "it); held fixed unless --refine-intrinsics. Default: COLMAP estimates");
  command->add_flag("--refine-intrinsics", o->refine_intrinsics,
                    "let COLMAP's bundle adjustment refine the given intrinsics");
  command->add_option("--scale-from", o->scale_from,
                      "poses.txt (TUM trajectory, world_from_cam, by timestamp) for a Sim(3) "
                      "alignment, or distance:IMAGE_A,IMAGE_B,METRES");
  command->add_option("--colmap", o->colmap, "the COLMAP program (default: colmap in PATH)");
  command
      ->add_option("--matcher", o->matcher,
                   "sequential (a video's neighbours, default) or exhaustive (every pair: "
                   "up to a few hundred frames, or stills in no order)")
      ->check(CLI::IsMember({"sequential", "exhaustive"}));
  command->add_option("--overlap", o->sequential_overlap,
                      "neighbouring frames matched with each frame (default 10)");
  command->add_option("--vocab-tree", *vocab,
                      "vocabulary tree file: enables loop detection in sequential matching");
  command->add_flag("--loop-closure", o->loop_closure,
                    "loop detection in sequential matching with a vocabulary tree built from "
                    "these frames' own features (WORK/vocab_tree.bin; Debian ships none)");
  command->add_option("--threads", o->threads, "COLMAP's threads (-1 = all cores, default)");
  command->add_option("--map", *map_out,
                      "then build the map here, as `sextant map build` does with its defaults "
                      "(use map build itself for other options)");
  command->add_flag("--no-progress", *no_progress, "no progress bars");

  OnRun(command, exit_code, [=] {
    reconstruct::ReconstructOptions options = *o;
    options.input = *input;
    options.work = *work;
    options.vocab_tree = *vocab;
    options.show_progress = !*no_progress;
    const reconstruct::ReconstructReport report = reconstruct::Reconstruct(options);
    PrintReport(report, *map_out);
    std::fflush(stdout);
    if (!map_out->empty()) {
      MapBuildJob job;  // `sextant map build`'s defaults
      job.sfm = report.model_dir;
      job.images = report.images_dir;
      job.out = *map_out;
      job.builder.show_progress = options.show_progress;
      BuildMapFile(job);
      fmt::print("map: {}\n", *map_out);
    }
  });
}

}  // namespace sextant::cli
