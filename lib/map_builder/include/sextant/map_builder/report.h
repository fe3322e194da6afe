// The map builder's report: the paper's Figs. 3, 4 and 6 as PNG and SVG, with their numbers in
// JSON beside them, and the table of keypoints kept for th_v x th_d (Fig. 4 as numbers).
#pragma once

#include <filesystem>

#include "sextant/map_builder/builder.h"

namespace sextant {

// Writes into `dir` (created if missing): fig3_n_i1.{png,svg,json}, fig4_n_i2.{...},
// fig6_per_image_th_d_<r>.{...} for each report radius, and summary.json. Needs statistics
// gathered with collect_report.
void WriteBuildReport(const BuildStatistics& statistics, const MapBuilderOptions& options,
                      const std::filesystem::path& dir);

// Keypoints a build with th_v and the i-th report radius as th_d would keep, under the
// options' rule (min_detection_ratio included), from the statistics alone.
std::size_t KeypointsKept(const BuildStatistics& statistics, const MapBuilderOptions& options,
                          std::size_t radius_index, int th_v);

}  // namespace sextant
