// Aligning one set of camera poses onto another: the Sim(3) between their worlds (Umeyama), from
// the centres, from centres and orientations, or with a fixed sensor offset on top.
#pragma once

#include <Eigen/Core>

#include <vector>

#include "sextant/core/rigid3.h"
#include "sextant/core/sim3.h"

namespace sextant {

// The similarity that best maps the estimated camera centres onto the true ones (Umeyama);
// needs 3 or more non-collinear centres, throws InputError otherwise.
Similarity3 AlignCentres(const std::vector<Eigen::Vector3d>& estimated,
                         const std::vector<Eigen::Vector3d>& truth);

// The similarity that best maps the estimated poses onto the true ones, centres and
// orientations both: Umeyama on the centres and on points along each camera's axes, as far out
// as weighs the orientations against the centres by how well each set agrees with itself (the
// centres' residual, the orientations' scatter). Over a short or straight path the centres
// alone leave the rotation loosely fixed; the orientations fix it. Throws like AlignCentres.
Similarity3 AlignPoses(const std::vector<Rigid3>& estimated_cam_from_world,
                       const std::vector<Rigid3>& truth_cam_from_world);

// For a truth measured on another sensor of the rig than the tracked camera (7-Scenes' depth
// camera, motion-capture markers): the similarity of the worlds and the fixed rigid pose of the
// tracked camera relative to the truth's sensor, truth_cam_from_world = offset *
// world.TransformPose(estimated_cam_from_world), in the truth's units. Alternates Umeyama on
// the centres (moved by the lever arm) with the lever arm's least-squares value, then takes
// the offset's rotation as the mean of truth_R * estimated_R^T. Needs rotations that vary for
// the lever arm (without, it comes out 0). Throws like AlignCentres.
struct SensorOffsetAlignment {
  Similarity3 world;
  Rigid3 truth_from_estimated;
  int iterations = 0;
};
SensorOffsetAlignment AlignWithSensorOffset(const std::vector<Rigid3>& estimated_cam_from_world,
                                            const std::vector<Rigid3>& truth_cam_from_world);

}  // namespace sextant
