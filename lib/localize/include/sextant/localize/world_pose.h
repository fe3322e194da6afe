// The estimated pose as robotics software wants it: the camera's pose in the world (ROS
// geometry_msgs convention) with its covariance over (x, y, z, rotation about x, y, z), the
// position being the camera centre and rotations small angles about the world's fixed axes.
#pragma once

#include "sextant/core/rigid3.h"
#include "sextant/localize/absolute_pose.h"

namespace sextant {

// Propagates the estimator's covariance (over a left rotation perturbation and the translation
// of cam_from_world, both in the camera frame) to world_from_cam's (centre, world rotation), to
// first order: C = -R^T t and R_world = R^T, so dC = -R^T [t]x w - R^T dt and dθ = -R^T w.
Matrix6d WorldPoseCovariance(const Rigid3& cam_from_world, const Matrix6d& covariance);

// A rig camera's covariance (the estimator's convention, in its frame) from the body's: with
// cam_from_world = cam_from_body * body_from_world, a body perturbation (exp(w) R, t + dt)
// is the camera's (exp(R_cb w) R_c, t_c + R_cb dt).
Matrix6d CameraCovarianceFromBody(const Rigid3& cam_from_body, const Matrix6d& body_covariance);

}  // namespace sextant
