// Pose lists and their errors against ground truth (the paper's eq. 3 and 4).
#pragma once

#include <cstdint>
#include <filesystem>
#include <istream>
#include <string>
#include <vector>

#include "sextant/core/rigid3.h"

namespace sextant {

// One registered image in COLMAP's images.txt form: `ID QW QX QY QZ TX TY TZ CAMERA_ID NAME`
// (cam_from_world), one line per image, '#' comments.
struct PoseEntry {
  std::uint32_t id = 0;
  Rigid3 cam_from_world;
  std::uint32_t camera_id = 1;
  std::string name;
};

std::vector<PoseEntry> ReadPoseList(const std::filesystem::path& path);
std::vector<PoseEntry> ReadPoseList(std::istream& in, const std::string& name);
void WritePoseList(const std::vector<PoseEntry>& poses, const std::filesystem::path& path);

// A TUM RGB-D benchmark trajectory: `timestamp tx ty tz qx qy qz qw` lines ('#' comments),
// the camera's position and orientation in the world (world_from_cam). Held here as
// cam_from_world like every pose in Sextant.
struct TimedPose {
  double timestamp = 0;  // seconds
  Rigid3 cam_from_world;
};
std::vector<TimedPose> ReadTumTrajectory(const std::filesystem::path& path);
std::vector<TimedPose> ReadTumTrajectory(std::istream& in, const std::string& name);
void WriteTumTrajectory(const std::vector<TimedPose>& poses, const std::filesystem::path& path);
// True when the file's first data line has the 8 numbers of a TUM trajectory line.
bool LooksLikeTumTrajectory(const std::filesystem::path& path);
// True when the file can be read and has no data line (only comments and blank lines): an empty
// pose list or trajectory, which is "nothing tracked" rather than a format error.
bool HasNoDataLines(const std::filesystem::path& path);
// For each estimate, the index of the truth entry nearest in time if within max_difference
// seconds (the TUM tools' association), else -1. `truth` sorted by time.
std::vector<int> AssociateByTime(const std::vector<TimedPose>& estimates,
                                 const std::vector<TimedPose>& truth, double max_difference);

struct PoseError {
  double rotation_deg = 0;          // eq. (4): angle of R_true R_est^T
  double translation_relative = 0;  // eq. (3): |t_true - t_est| / |t_est|
  double centre_m = 0;              // distance between the camera centres (world units)
};
PoseError ComparePoses(const Rigid3& estimated, const Rigid3& truth);

// A similarity x -> scale * R x + t.
struct Similarity3 {
  double scale = 1;
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  // The camera pose expressed in the similarity's target frame.
  Rigid3 TransformPose(const Rigid3& cam_from_world) const;
  Eigen::Vector3d operator*(const Eigen::Vector3d& x) const {
    return scale * (rotation * x) + translation;
  }
};
// The similarity that best maps the estimated camera centres onto the true ones (Umeyama);
// needs 3 or more non-collinear centres, throws InputError otherwise.
Similarity3 AlignCentres(const std::vector<Eigen::Vector3d>& estimated,
                         const std::vector<Eigen::Vector3d>& truth);

// The similarity that best maps the estimated poses onto the true ones, centres and
// orientations both: Umeyama on the centres and on points one trajectory extent along each
// camera's axes. Over a short or straight path the centres alone leave the rotation about the
// path loosely fixed; the orientations fix it. Throws like AlignCentres.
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
