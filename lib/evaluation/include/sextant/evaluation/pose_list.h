// Lists of named camera poses (cam_from_world), the one home of their readers and writers:
// - COLMAP's images.txt lines, what `sextant locate --out` writes;
// - `cameras_w2c.txt`, the ground truth of Sextant's data sets and of `sextant synth` (a '#'
//   header, then `name w h fx fy cx cy skew qw qx qy qz tx ty tz` per line: world-to-camera,
//   Sextant's pixel convention).
// TUM trajectories (timed poses) are in tum_trajectory.h.
#pragma once

#include <cstdint>
#include <filesystem>
#include <istream>
#include <string>
#include <vector>

#include "sextant/core/camera.h"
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

// Throws InputError "file:line: what" for a malformed line or a bad rotation.
std::vector<PoseEntry> ReadPoseList(const std::filesystem::path& path);
std::vector<PoseEntry> ReadPoseList(std::istream& in, const std::string& name);
void WritePoseList(const std::vector<PoseEntry>& poses, const std::filesystem::path& path);

struct PosedCamera {
  std::string name;
  Camera camera;  // PINHOLE
  Rigid3 cam_from_world;
};

// Throws InputError "file:line: what" for a malformed line, a non-finite value, a non-zero
// skew (not supported by Sextant's camera models) or a repeated name.
std::vector<PosedCamera> ReadPosedCameras(const std::filesystem::path& path);
std::vector<PosedCamera> ReadPosedCameras(std::istream& in, const std::string& name);
void WritePosedCameras(const std::vector<PosedCamera>& cameras, const std::filesystem::path& path);

// True when the file can be read and has no data line (only comments and blank lines): an empty
// pose list or trajectory, which is "nothing tracked" rather than a format error.
bool HasNoDataLines(const std::filesystem::path& path);

}  // namespace sextant
