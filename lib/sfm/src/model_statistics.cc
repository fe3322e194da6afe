#include "sextant/sfm/model_statistics.h"

#include <algorithm>
#include <numeric>
#include <vector>

namespace sextant {
namespace {

// The q-quantile of `values` (nearest rank); reorders them.
double Quantile(std::vector<double>& values, double q) {
  if (values.empty()) return 0;
  const auto k = static_cast<std::size_t>(q * static_cast<double>(values.size() - 1) + 0.5);
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
  return values[k];
}

double Mean(const std::vector<double>& values) {
  if (values.empty()) return 0;
  return std::accumulate(values.begin(), values.end(), 0.0) / static_cast<double>(values.size());
}

}  // namespace

ModelStatistics MeasureModel(const Reconstruction& rec) {
  ModelStatistics s;
  for (const auto& [id, camera] : rec.cameras) {
    if (camera.width * camera.height > s.image_width * s.image_height) {
      s.image_width = camera.width;
      s.image_height = camera.height;
    }
  }
  std::vector<double> errors, lengths;
  for (const Point3D& point : rec.points) {
    if (point.track.empty()) continue;
    lengths.push_back(static_cast<double>(point.track.size()));
    for (const TrackElement& element : point.track) {
      const auto image = rec.images.find(element.image_id);
      if (image == rec.images.end()) continue;
      const auto camera = rec.cameras.find(image->second.camera_id);
      if (camera == rec.cameras.end() || element.point2d_idx >= image->second.points2d.size()) {
        continue;
      }
      const Eigen::Vector3d x = image->second.cam_from_world * point.xyz;
      if (!(x.z() > 0)) continue;
      const Eigen::Vector2d uv = camera->second.ImageFromCam(x);
      errors.push_back((uv - image->second.points2d[element.point2d_idx].xy).norm());
    }
  }
  s.points = lengths.size();
  s.observations = errors.size();
  s.reprojection_mean_px = Mean(errors);
  s.reprojection_median_px = Quantile(errors, 0.5);
  s.reprojection_p90_px = Quantile(errors, 0.9);
  s.track_length_mean = Mean(lengths);
  s.track_length_median = Quantile(lengths, 0.5);
  return s;
}

}  // namespace sextant
