#include <fmt/format.h>

#include <algorithm>
#include <string>

#include "sextant/core/error.h"
#include "sextant/map_builder/builder.h"

namespace sextant {

void MapBuilderOptions::Check() const {
  auto fail = [](const std::string& what) { throw InputError("map builder option " + what); };
  if (!(th_d > 0 && th_d < 1000)) fail(fmt::format("th_d must be in (0, 1000) px, got {}", th_d));
  forest.Check();
  if (!(th_d_error_factor > 0 && th_d_error_factor < 100)) {
    fail(fmt::format("th_d_error_factor must be in (0, 100), got {}", th_d_error_factor));
  }
  if (!(th_d_max >= th_d && th_d_max < 1000)) {
    fail(fmt::format("th_d_max must be in [th_d, 1000) px, got {}", th_d_max));
  }
  if (th_v < 0 || th_v > 65534) fail(fmt::format("th_v must be in [0, 65534], got {}", th_v));
  if (!(min_detection_ratio >= 0 && min_detection_ratio <= 1)) {
    fail(fmt::format("min_detection_ratio must be in [0, 1], got {}", min_detection_ratio));
  }
  if (!(max_view_angle_deg > 0 && max_view_angle_deg <= 180)) {
    fail(fmt::format("max_view_angle must be in (0, 180] degrees, got {}", max_view_angle_deg));
  }
  if (!(same_position_px >= 0 && same_position_px < th_d)) {
    fail("same_position_px must be in [0, th_d)");
  }
  if (!(occlusion_cell_px >= 1 && occlusion_cell_px <= 256)) {
    fail("occlusion_cell_px must be in [1, 256]");
  }
  if (!(occlusion_depth_tolerance >= 0 && occlusion_depth_tolerance < 1)) {
    fail("occlusion_depth_tolerance must be in [0, 1)");
  }
  if (report_radii.size() > 8) fail("report_radii holds at most 8 radii");
  for (double r : report_radii) {
    if (!(r > 0 && r < 1000)) fail("report_radii must be in (0, 1000) px");
  }
  if (num_threads < 0) fail("num_threads must be >= 0");
  if (!(refine_min_angle_deg >= 0 && refine_min_angle_deg < 90)) {
    fail(fmt::format("refine_min_angle_deg must be in [0, 90), got {}", refine_min_angle_deg));
  }
}

MapBuilderOptions MapBuilderOptions::Paper() {
  MapBuilderOptions o;
  o.th_d = 5;
  o.th_d_from_model = false;
  o.th_v = 7;
  o.min_detection_ratio = 0;
  o.duplicates = DuplicateRule::kLiteral;
  o.aggregation = DescriptorAggregation::kMean;
  return o;
}

double MatchRadiusFor(const MapBuilderOptions& options, const ModelStatistics& model) {
  if (!options.th_d_from_model || !model.HasReprojection()) return options.th_d;
  const double from_model = options.th_d_error_factor * model.reprojection_median_px;
  return std::max(options.th_d, std::min(from_model, options.th_d_max));
}

}  // namespace sextant
