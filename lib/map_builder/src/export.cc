#include "sextant/map_builder/export.h"

#include "sextant/sfm/ply.h"

namespace sextant {

void ExportMapPly(const KeypointMap& map, const Reconstruction* cloud,
                  const std::filesystem::path& path) {
  PointCloud out;
  const Eigen::Matrix<std::uint8_t, 3, 1> grey(160, 160, 160), red(230, 20, 20);
  if (cloud != nullptr) {
    for (const Point3D& p : cloud->points) {
      out.positions.push_back(p.xyz);
      out.colors.push_back(grey);
    }
  }
  for (const Eigen::Vector3d& p : map.positions) {
    out.positions.push_back(p);
    out.colors.push_back(red);
  }
  WritePly(out, path);
}

}  // namespace sextant
