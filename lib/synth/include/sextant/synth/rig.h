// A camera rig for `sextant synth --rig`: cameras fixed on a moving body, each rendered and
// written like the video, with the body's and every camera's exact pose (the body's path:
// RigTrajectory in dataset.h).
//
// Body frame (REP 103): x forward, y left, z up. Camera frame: the optical frame, z forward,
// x right, y down. A camera's mounting is base_from_cam (sextantd's `camera_in_base`).
#pragma once

#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "sextant/core/rigid3.h"

namespace sextant::synth {

struct RigCamera {
  std::string name;
  Rigid3 base_from_cam;
};

// The cameras of a rig spec: "tri" (three cameras 120 degrees apart in yaw on a 5 cm ring,
// 35 degrees down), "stereo" (a forward pair 0.12 m apart, 45 degrees down) or a list of
// "NAME:X,Y,Z,YAW,PITCH[,ROLL]" separated by ';': the camera's centre in the body (metres), its
// yaw about the body's z (degrees, left positive), pitch (degrees, down positive) and roll about
// its optical axis (degrees, clockwise in the image positive). Throws InputError on a bad spec.
std::vector<RigCamera> ParseRig(std::string_view spec);

// The mounting of a camera at `centre` in the body, turned by yaw, pitch and roll (radians) as
// ParseRig reads them: yaw 0, pitch 0, roll 0 looks along the body's x with image right to -y.
Rigid3 MountCamera(const Eigen::Vector3d& centre, double yaw, double pitch, double roll);

struct RigOptions {
  std::vector<RigCamera> cameras;  // none: no rig
  int train_sets = 16;             // RigTrainingBodies: each adds one view per camera to train/
  // Per camera name: frames rendered and stamped at t + offset (a camera out of sync).
  std::map<std::string, double> offset_s;
  // Per camera name: frames black from this time (its own stamps) on (a covered lens).
  std::map<std::string, double> cover_from_s;

  bool enabled() const { return !cameras.empty(); }
  void Check() const;  // throws InputError naming the field
};

}  // namespace sextant::synth
