// TUM RGB-D benchmark trajectories: `timestamp tx ty tz qx qy qz qw` lines ('#' comments), the
// camera's position and orientation in the world (world_from_cam). Held here as cam_from_world
// like every pose in Sextant.
#pragma once

#include <filesystem>
#include <istream>
#include <string>
#include <vector>

#include "sextant/core/rigid3.h"

namespace sextant {

struct TimedPose {
  double timestamp = 0;  // seconds
  Rigid3 cam_from_world;
};

// Throws InputError "file:line: what" for a malformed line or timestamps that do not increase.
std::vector<TimedPose> ReadTumTrajectory(const std::filesystem::path& path);
std::vector<TimedPose> ReadTumTrajectory(std::istream& in, const std::string& name);
// The file's poses as it holds them, world_from_cam (the camera's centre is the translation):
// what a test or bench compares a published pose with.
std::vector<Rigid3> ReadWorldFromCam(const std::filesystem::path& path);
void WriteTumTrajectory(const std::vector<TimedPose>& poses, const std::filesystem::path& path);
// True when the file's first data line has the 8 numbers of a TUM trajectory line.
bool LooksLikeTumTrajectory(const std::filesystem::path& path);

// For each estimate, the index of the truth entry nearest in time if within max_difference
// seconds (the TUM tools' association), else -1. `truth` sorted by time.
std::vector<int> AssociateByTime(const std::vector<TimedPose>& estimates,
                                 const std::vector<TimedPose>& truth, double max_difference);

}  // namespace sextant
