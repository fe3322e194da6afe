// Export of a map as a coloured point cloud, like the paper's Fig. 5.
#pragma once

#include <filesystem>

#include "sextant/map/keypoint_map.h"
#include "sextant/sfm/reconstruction.h"

namespace sextant {

// Writes a PLY with the map's keypoints in red over the reconstruction's other points in grey
// (`cloud` may be null: keypoints only). Written atomically.
void ExportMapPly(const KeypointMap& map, const Reconstruction* cloud,
                  const std::filesystem::path& path);

}  // namespace sextant
