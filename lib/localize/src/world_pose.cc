#include "sextant/localize/world_pose.h"

namespace sextant {

Matrix6d WorldPoseCovariance(const Rigid3& cam_from_world, const Matrix6d& covariance) {
  const Eigen::Matrix3d rt = cam_from_world.rotation.toRotationMatrix().transpose();
  const Eigen::Vector3d& t = cam_from_world.translation;
  Eigen::Matrix3d t_cross;
  t_cross << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
  Matrix6d jacobian = Matrix6d::Zero();  // rows: centre, world rotation; columns: w, dt
  jacobian.block<3, 3>(0, 0) = -rt * t_cross;
  jacobian.block<3, 3>(0, 3) = -rt;
  jacobian.block<3, 3>(3, 0) = -rt;
  return jacobian * covariance * jacobian.transpose();
}

Matrix6d CameraCovarianceFromBody(const Rigid3& cam_from_body, const Matrix6d& body_covariance) {
  const Eigen::Matrix3d r = cam_from_body.rotation.toRotationMatrix();
  Matrix6d jacobian = Matrix6d::Zero();
  jacobian.block<3, 3>(0, 0) = r;
  jacobian.block<3, 3>(3, 3) = r;
  return jacobian * body_covariance * jacobian.transpose();
}

}  // namespace sextant
