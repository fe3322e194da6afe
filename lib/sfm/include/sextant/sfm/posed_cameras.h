// Lists of posed cameras: the `cameras_w2c.txt` format of Sextant's data sets and of
// `sextant synth` (a '#' header, then `name w h fx fy cx cy skew qw qx qy qz tx ty tz` per
// line: world-to-camera, Sextant's pixel convention).
#pragma once

#include <filesystem>
#include <istream>
#include <string>
#include <vector>

#include "sextant/core/camera.h"
#include "sextant/core/rigid3.h"

namespace sextant {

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

}  // namespace sextant
