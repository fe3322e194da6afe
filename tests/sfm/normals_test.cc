// Normal estimation: PCA on a plane, orientation toward the cameras, view directions.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "sextant/core/error.h"
#include "sextant/sfm/normals.h"

namespace sextant {
namespace {

double AngleDegrees(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180 / M_PI;
}

void AddCamera(std::uint32_t id, const Eigen::Vector3d& centre, Reconstruction* rec) {
  Image image;
  image.id = id;
  image.camera_id = 1;
  image.cam_from_world.rotation =
      Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * id, Eigen::Vector3d::UnitY()));
  image.cam_from_world.translation = -(image.cam_from_world.rotation * centre);
  rec->images.emplace(id, image);
}

// A 20x20 grid on the plane through `origin` with normal `n`, slightly noisy, and four cameras
// on the side `side * n`.
Reconstruction PlaneScene(const Eigen::Vector3d& n, double side) {
  const Eigen::Vector3d u = n.unitOrthogonal(), v = n.cross(u);
  const Eigen::Vector3d origin(1, -2, 0.5);
  Reconstruction rec;
  for (int i = 0; i < 20; ++i) {
    for (int j = 0; j < 20; ++j) {
      Point3D p;
      p.id = static_cast<std::uint64_t>(i * 20 + j + 1);
      const double noise = 1e-3 * std::sin(12.9898 * i + 78.233 * j);
      p.xyz = origin + 0.1 * i * u + 0.1 * j * v + noise * n;
      rec.points.push_back(p);
    }
  }
  const Eigen::Vector3d centre = origin + u + v + side * 5 * n;
  AddCamera(1, centre + u, &rec);
  AddCamera(2, centre - u, &rec);
  AddCamera(3, centre + 2 * v, &rec);
  AddCamera(4, centre - v, &rec);
  return rec;
}

TEST(Normals, PcaOnAPlanePointsTowardTheCameras) {
  const Eigen::Vector3d n = Eigen::Vector3d(0.3, -0.2, 0.93).normalized();
  for (double side : {1.0, -1.0}) {
    Reconstruction rec = PlaneScene(n, side);
    // Half of the points have a track (toward cameras 1 and 3), half orient by all cameras.
    for (std::size_t i = 0; i < rec.points.size(); i += 2) rec.points[i].track = {{1, 0}, {3, 0}};
    EstimateNormals({}, &rec);
    EXPECT_EQ(rec.normal_source, NormalSource::kPca);
    ASSERT_EQ(rec.normals.size(), rec.points.size());
    for (std::size_t i = 0; i < rec.points.size(); ++i) {
      EXPECT_NEAR(rec.normals[i].norm(), 1, 1e-12);
      EXPECT_LT(AngleDegrees(rec.normals[i], side * n), 2.0) << "point " << i << " side " << side;
    }
  }
}

TEST(Normals, ViewDirectionIsTheMeanDirectionToTheObservingCameras) {
  Reconstruction rec;
  AddCamera(1, Eigen::Vector3d(0, 0, 2), &rec);
  AddCamera(2, Eigen::Vector3d(3, 0, 0), &rec);
  AddCamera(3, Eigen::Vector3d(0, 5, 0), &rec);
  Point3D observed;
  observed.id = 1;
  observed.track = {{1, 0}, {2, 0}};
  Point3D unobserved;
  unobserved.id = 2;
  rec.points = {observed, unobserved};
  NormalEstimationOptions options;
  options.method = NormalSource::kViewDirection;
  EstimateNormals(options, &rec);
  EXPECT_EQ(rec.normal_source, NormalSource::kViewDirection);
  ASSERT_EQ(rec.normals.size(), 2u);
  EXPECT_NEAR((rec.normals[0] - Eigen::Vector3d(1, 0, 1).normalized()).norm(), 0, 1e-12);
  EXPECT_NEAR((rec.normals[1] - Eigen::Vector3d(1, 1, 1).normalized()).norm(), 0, 1e-12);

  // PCA with fewer than three neighbours falls back to the same directions.
  EstimateNormals({}, &rec);
  EXPECT_EQ(rec.normal_source, NormalSource::kPca);
  EXPECT_NEAR((rec.normals[0] - Eigen::Vector3d(1, 0, 1).normalized()).norm(), 0, 1e-12);
}

TEST(Normals, NonFlatNeighbourhoodFallsBackToTheViewDirection) {
  Reconstruction rec;
  AddCamera(1, Eigen::Vector3d(0, 0, 10), &rec);
  // The eight corners of a cube: no plane fits.
  for (int i = 0; i < 8; ++i) {
    Point3D p;
    p.id = static_cast<std::uint64_t>(i + 1);
    p.xyz = Eigen::Vector3d(i & 1, (i >> 1) & 1, (i >> 2) & 1);
    rec.points.push_back(p);
  }
  EstimateNormals({}, &rec);
  for (std::size_t i = 0; i < rec.points.size(); ++i) {
    const Eigen::Vector3d view = (Eigen::Vector3d(0, 0, 10) - rec.points[i].xyz).normalized();
    EXPECT_NEAR((rec.normals[i] - view).norm(), 0, 1e-12) << "point " << i;
  }
}

TEST(Normals, OptionsAreChecked) {
  NormalEstimationOptions options;
  EXPECT_NO_THROW(options.Check());
  options.num_neighbours = 2;
  EXPECT_THROW(options.Check(), InputError);
  options = {};
  options.max_flatness_ratio = 0;
  EXPECT_THROW(options.Check(), InputError);
  options.max_flatness_ratio = std::nan("");
  EXPECT_THROW(options.Check(), InputError);
  options = {};
  options.method = NormalSource::kInput;
  EXPECT_THROW(options.Check(), InputError);
  Reconstruction no_cameras;
  no_cameras.points.resize(3);
  EXPECT_THROW(EstimateNormals({}, &no_cameras), InputError);
}

TEST(Normals, SourceNames) {
  EXPECT_EQ(NormalSourceName(NormalSource::kNone), "none");
  EXPECT_EQ(NormalSourceName(NormalSource::kInput), "input");
  EXPECT_EQ(NormalSourceName(NormalSource::kPca), "pca");
  EXPECT_EQ(NormalSourceName(NormalSource::kViewDirection), "view-direction");
}

}  // namespace
}  // namespace sextant
