// Rigid transforms, named target_from_source (cam_from_world: x_cam = R * x_world + t).
//
// The rotation is an Eigen unit quaternion: in memory Eigen stores (x, y, z, w); every file format
// Sextant reads or writes puts w first (qw qx qy qz), as COLMAP and cameras_w2c.txt do.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace sextant {

struct Rigid3 {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Eigen::Vector3d operator*(const Eigen::Vector3d& x) const { return rotation * x + translation; }
  Rigid3 Inverse() const {
    const Eigen::Quaterniond inv = rotation.conjugate();
    return {inv, -(inv * translation)};
  }
  // For cam_from_world: the camera centre in world coordinates, C = -R^T t.
  Eigen::Vector3d Centre() const { return -(rotation.conjugate() * translation); }
  Eigen::Matrix<double, 3, 4> Matrix() const {
    Eigen::Matrix<double, 3, 4> m;
    m.leftCols<3>() = rotation.toRotationMatrix();
    m.col(3) = translation;
    return m;
  }
};

inline Rigid3 operator*(const Rigid3& a, const Rigid3& b) {
  return {a.rotation * b.rotation, a.rotation * b.translation + a.translation};
}

}  // namespace sextant
