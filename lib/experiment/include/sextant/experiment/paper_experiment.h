// The paper's experiment (Lin et al. 2013, sec. 3) end to end on a data set: a train/query
// split, maps for a sweep of th_v (th_d 5), of th_d (th_v 0, all points) and with the map
// builder's defaults for comparison, repeated pose estimates per query with mean and standard
// deviation, tables, plots like Fig. 8 and overlays like Fig. 9.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace sextant {

struct PaperExperimentOptions {
  int repeats = 30;                                      // pose estimates per query and setting
  std::vector<int> th_v_sweep = {4, 5, 6, 7};            // with th_d = 5 (Fig. 8a, c)
  std::vector<double> th_d_sweep = {5, 3, 1, 0.7, 0.5};  // with th_v = 0 (Fig. 8b, d)
  bool show_progress = true;
  void Check() const;
};

// `dataset` holds images/, cameras_w2c.txt and colmap/train_split/ (or colmap/sparse_* with
// the queries excluded). Queries: every fourth image of cameras_w2c.txt from the third. Writes
// into `out`: table.md, results.json, the four Fig. 8 panels fig8a_rotation_th_v,
// fig8b_rotation_th_d, fig8c_translation_th_v and fig8d_translation_th_d (.png, .svg, .json),
// and fig9_<query>.png overlays. Returns the Markdown table.
std::string RunPaperExperiment(const std::filesystem::path& dataset,
                               const std::filesystem::path& out,
                               const PaperExperimentOptions& options);

}  // namespace sextant
