// Compares two reconstructions (points by id in any order, tracks as sets), and walks a
// model's observations.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <utility>
#include <vector>

#include "sextant/sfm/reconstruction.h"

namespace sextant {

// One observation of a model's point, with where the model projects it.
struct Observation {
  const Point3D& point;
  const Image& image;
  const Point2D& point2d;     // the observed keypoint
  Eigen::Vector3d in_cam;     // the point in the image's camera frame
  Eigen::Vector2d projected;  // its projection through the image's camera
};

// Calls f(observation) for every element of every point's track.
template <typename F>
void ForEachObservation(const Reconstruction& rec, F&& f) {
  for (const Point3D& point : rec.points) {
    for (const TrackElement& element : point.track) {
      const Image& image = rec.images.at(element.image_id);
      const Eigen::Vector3d in_cam = image.cam_from_world * point.xyz;
      f(Observation{point, image, image.points2d.at(element.point2d_idx), in_cam,
                    rec.cameras.at(image.camera_id).ImageFromCam(in_cam)});
    }
  }
}

// `tolerance` applies to poses and 3D positions; pixel values pass through the +-0.5 shift of
// the COLMAP convention, which may round, so they are compared to 1e-9 px.
inline void ExpectSameModel(const Reconstruction& a, const Reconstruction& b, double tolerance) {
  constexpr double kPixelTolerance = 1e-9;
  ASSERT_EQ(a.cameras.size(), b.cameras.size());
  for (const auto& [id, ca] : a.cameras) {
    ASSERT_TRUE(b.cameras.contains(id)) << "camera " << id;
    const Camera& cb = b.cameras.at(id);
    EXPECT_EQ(ca.model, cb.model);
    EXPECT_EQ(ca.width, cb.width);
    EXPECT_EQ(ca.height, cb.height);
    const std::vector<double> pa = ca.ToColmapParams(), pb = cb.ToColmapParams();
    ASSERT_EQ(pa.size(), pb.size());
    for (std::size_t i = 0; i < pa.size(); ++i) EXPECT_NEAR(pa[i], pb[i], kPixelTolerance);
  }

  ASSERT_EQ(a.images.size(), b.images.size());
  for (const auto& [id, ia] : a.images) {
    ASSERT_TRUE(b.images.contains(id)) << "image " << id;
    const Image& ib = b.images.at(id);
    EXPECT_EQ(ia.name, ib.name);
    EXPECT_EQ(ia.camera_id, ib.camera_id);
    EXPECT_LE((ia.cam_from_world.rotation.coeffs() - ib.cam_from_world.rotation.coeffs())
                  .lpNorm<Eigen::Infinity>(),
              tolerance)
        << "image " << id;
    EXPECT_LE(
        (ia.cam_from_world.translation - ib.cam_from_world.translation).lpNorm<Eigen::Infinity>(),
        tolerance)
        << "image " << id;
    ASSERT_EQ(ia.points2d.size(), ib.points2d.size()) << "image " << id;
    for (std::size_t i = 0; i < ia.points2d.size(); ++i) {
      EXPECT_EQ(ia.points2d[i].point3d_id, ib.points2d[i].point3d_id);
      EXPECT_LE((ia.points2d[i].xy - ib.points2d[i].xy).lpNorm<Eigen::Infinity>(), kPixelTolerance)
          << "image " << id << " 2D point " << i;
    }
  }

  ASSERT_EQ(a.points.size(), b.points.size());
  std::map<std::uint64_t, const Point3D*> b_points;
  for (const Point3D& p : b.points) b_points[p.id] = &p;
  auto as_set = [](const std::vector<TrackElement>& track) {
    std::vector<std::pair<std::uint32_t, std::uint32_t>> out;
    for (const TrackElement& e : track) out.emplace_back(e.image_id, e.point2d_idx);
    std::sort(out.begin(), out.end());
    return out;
  };
  for (const Point3D& pa : a.points) {
    const auto it = b_points.find(pa.id);
    ASSERT_NE(it, b_points.end()) << "point " << pa.id;
    const Point3D& pb = *it->second;
    EXPECT_LE((pa.xyz - pb.xyz).lpNorm<Eigen::Infinity>(), tolerance) << "point " << pa.id;
    EXPECT_EQ(pa.rgb, pb.rgb) << "point " << pa.id;
    EXPECT_NEAR(pa.error, pb.error, 1e-12) << "point " << pa.id;
    EXPECT_EQ(as_set(pa.track), as_set(pb.track)) << "point " << pa.id;
  }
}

}  // namespace sextant
