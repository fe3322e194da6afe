#include "sextant/sfm/normals.h"

#include <fmt/format.h>
#include <nanoflann.hpp>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <unordered_map>
#include <vector>

#include "sextant/core/error.h"
#include "sextant/core/parallel.h"

namespace sextant {
namespace {

struct PointsAdaptor {
  const std::vector<Point3D>& points;
  std::size_t kdtree_get_point_count() const { return points.size(); }
  double kdtree_get_pt(std::size_t i, std::size_t dim) const { return points[i].xyz[dim]; }
  template <class BoundingBox>
  bool kdtree_get_bbox(BoundingBox&) const {
    return false;
  }
};

using KdTree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, PointsAdaptor>,
                                        PointsAdaptor, 3, std::uint32_t>;

// Closer than this to a camera centre, a point has no direction toward it.
constexpr double kMinDistance = 1e-12;

class Orienter {
 public:
  explicit Orienter(const Reconstruction& rec) {
    for (const auto& [id, image] : rec.images) {
      const Eigen::Vector3d centre = image.cam_from_world.Centre();
      centre_of_image_.emplace(id, centre);
      all_centres_.push_back(centre);
    }
  }

  // Mean unit direction from the point to its observing cameras (all cameras for an empty
  // track), normalized; throws when no camera gives a direction.
  Eigen::Vector3d ViewDirection(const Point3D& point) const {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (const TrackElement& element : point.track) {
      const auto it = centre_of_image_.find(element.image_id);
      if (it != centre_of_image_.end()) Accumulate(point.xyz, it->second, &sum);
    }
    if (sum.norm() < kMinDistance) {
      sum.setZero();
      for (const Eigen::Vector3d& centre : all_centres_) Accumulate(point.xyz, centre, &sum);
    }
    if (sum.norm() < kMinDistance) {
      // Cameras in exactly opposite directions: any one of them will do.
      for (const Eigen::Vector3d& centre : all_centres_) {
        if ((centre - point.xyz).norm() > kMinDistance) return (centre - point.xyz).normalized();
      }
      throw InputError(
          fmt::format("cannot orient the normal of point {}: it lies on every "
                      "camera centre",
                      point.id));
    }
    return sum.normalized();
  }

 private:
  static void Accumulate(const Eigen::Vector3d& x, const Eigen::Vector3d& centre,
                         Eigen::Vector3d* sum) {
    const Eigen::Vector3d d = centre - x;
    const double norm = d.norm();
    if (norm > kMinDistance) *sum += d / norm;
  }

  std::unordered_map<std::uint32_t, Eigen::Vector3d> centre_of_image_;
  std::vector<Eigen::Vector3d> all_centres_;
};

}  // namespace

void NormalEstimationOptions::Check() const {
  if (method != NormalSource::kPca && method != NormalSource::kViewDirection) {
    throw InputError(
        fmt::format("normal estimation: the method must be pca or view-direction, "
                    "got {}",
                    NormalSourceName(method)));
  }
  if (num_neighbours < 3 || num_neighbours > 1000) {
    throw InputError(
        fmt::format("normal estimation: the number of neighbours must be 3 to 1000, "
                    "got {}",
                    num_neighbours));
  }
  if (!(max_flatness_ratio > 0 && max_flatness_ratio <= 1)) {
    throw InputError(fmt::format("normal estimation: the flatness ratio must be in (0, 1], got {}",
                                 max_flatness_ratio));
  }
}

void EstimateNormals(const NormalEstimationOptions& options, Reconstruction* rec) {
  options.Check();
  const std::vector<Point3D>& points = rec->points;
  const std::size_t n = points.size();
  std::vector<Eigen::Vector3d> normals(n, Eigen::Vector3d::Zero());
  if (n > 0 && rec->images.empty()) {
    throw InputError("cannot orient normals: the reconstruction has no images");
  }
  if (n >= std::numeric_limits<std::uint32_t>::max()) {
    throw InputError(fmt::format("normal estimation: too many points ({})", n));
  }
  const Orienter orienter(*rec);

  if (options.method == NormalSource::kViewDirection) {
    ParallelFor(n, [&](std::size_t i) { normals[i] = orienter.ViewDirection(points[i]); },
                {.num_threads = 0, .label = "", .show_progress = false});
  } else {
    const PointsAdaptor adaptor{points};
    const KdTree tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10));
    // The point itself comes back as its own nearest neighbour.
    const std::size_t k =
        std::min<std::size_t>(static_cast<std::size_t>(options.num_neighbours) + 1, n);
    ParallelFor(n,
                [&](std::size_t i) {
                  const Eigen::Vector3d view = orienter.ViewDirection(points[i]);
                  std::vector<std::uint32_t> indices(k);
                  std::vector<double> distances(k);
                  const std::size_t found =
                      tree.knnSearch(points[i].xyz.data(), k, indices.data(), distances.data());
                  if (found < 4) {  // fewer than 3 neighbours besides the point
                    normals[i] = view;
                    return;
                  }
                  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
                  for (std::size_t j = 0; j < found; ++j) mean += points[indices[j]].xyz;
                  mean /= static_cast<double>(found);
                  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
                  for (std::size_t j = 0; j < found; ++j) {
                    const Eigen::Vector3d d = points[indices[j]].xyz - mean;
                    covariance += d * d.transpose();
                  }
                  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(covariance);
                  const Eigen::Vector3d& eigenvalues = solver.eigenvalues();  // ascending
                  // A line or a blob has no plane: fall back to the view direction.
                  if (solver.info() != Eigen::Success || !(eigenvalues[1] > 0) ||
                      eigenvalues[0] > options.max_flatness_ratio * eigenvalues[1]) {
                    normals[i] = view;
                    return;
                  }
                  Eigen::Vector3d normal = solver.eigenvectors().col(0).normalized();
                  if (normal.dot(view) < 0) normal = -normal;
                  normals[i] = normal;
                },
                {.num_threads = 0, .label = "", .show_progress = false});
  }
  rec->normals = std::move(normals);
  rec->normal_source = options.method;
}

}  // namespace sextant
