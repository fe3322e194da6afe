// libFuzzer target: the line-based lists Sextant reads (cameras_w2c.txt, pose lists in
// images.txt form, TUM trajectories, TUM-style rgb.txt replay lists); the first byte picks
// which.
#include <cstdint>
#include <sstream>
#include <string>

#include "sextant/capture/replay.h"
#include "sextant/core/error.h"
#include "sextant/evaluation/pose_list.h"
#include "sextant/evaluation/tum_trajectory.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  std::istringstream in(std::string(reinterpret_cast<const char*>(data) + 1, size - 1));
  try {
    switch (data[0] % 4) {
      case 0:
        sextant::ReadPosedCameras(in, "cameras_w2c.txt");
        break;
      case 1:
        sextant::ReadPoseList(in, "poses.txt");
        break;
      case 2:
        sextant::ReadTumTrajectory(in, "groundtruth.txt");
        break;
      default:
        sextant::ReadReplayList(in, "rgb.txt", "frames");
        break;
    }
  } catch (const sextant::InputError&) {
  }
  return 0;
}
