// Similarities (Sim(3)): x -> scale * R x + t, the map between two worlds that differ in units,
// orientation and origin (a reconstruction's and a ground truth's).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "sextant/core/rigid3.h"

namespace sextant {

struct Similarity3 {
  double scale = 1;
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Eigen::Vector3d operator*(const Eigen::Vector3d& x) const {
    return scale * (rotation * x) + translation;
  }
  // The camera pose (cam_from_world) expressed in the similarity's target world, with its
  // translation in the target's units.
  Rigid3 TransformPose(const Rigid3& cam_from_world) const {
    // x_world' = s R x_world + t, so x_cam = R_c (R^T (x' - t) / s) + t_c.
    const Eigen::Quaterniond r = cam_from_world.rotation * rotation.conjugate();
    const Eigen::Vector3d t = scale * cam_from_world.translation - r * translation;
    return {r.normalized(), t};
  }
};

}  // namespace sextant
