#include "sextant/evaluation/pose_list.h"

#include <fmt/format.h>

#include <cmath>
#include <fstream>
#include <set>
#include <string_view>
#include <utility>

#include "sextant/core/atomic_file.h"
#include "sextant/core/error.h"
#include "sextant/internal/text_parse.h"

namespace sextant {

std::vector<PoseEntry> ReadPoseList(std::istream& in, const std::string& name) {
  std::vector<PoseEntry> poses;
  internal::LineReader reader(in, name);
  std::string_view line;
  while (reader.NextData(&line)) {
    internal::Fields f(reader, line);
    PoseEntry e;
    e.id = f.Integer<std::uint32_t>("the image id");
    const double qw = f.Double("QW"), qx = f.Double("QX"), qy = f.Double("QY"), qz = f.Double("QZ");
    const double tx = f.Double("TX"), ty = f.Double("TY"), tz = f.Double("TZ");
    e.camera_id = f.Integer<std::uint32_t>("the camera id");
    e.name = std::string(f.Rest("the image name"));
    if (std::string problem = internal::MakeRotation(qw, qx, qy, qz, &e.cam_from_world.rotation);
        !problem.empty()) {
      reader.Fail(problem);
    }
    e.cam_from_world.translation = {tx, ty, tz};
    poses.push_back(std::move(e));
  }
  return poses;
}

std::vector<PoseEntry> ReadPoseList(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) ThrowInputError(path, "cannot open pose list");
  return ReadPoseList(in, path.string());
}

void WritePoseList(const std::vector<PoseEntry>& poses, const std::filesystem::path& path) {
  WriteFileAtomically(path, [&](std::ostream& out) {
    out << "# ID QW QX QY QZ TX TY TZ CAMERA_ID NAME (cam_from_world, COLMAP images.txt order)\n";
    for (const PoseEntry& e : poses) {
      const Eigen::Quaterniond& q = e.cam_from_world.rotation;
      const Eigen::Vector3d& t = e.cam_from_world.translation;
      out << fmt::format("{} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {} {}\n", e.id,
                         q.w(), q.x(), q.y(), q.z(), t.x(), t.y(), t.z(), e.camera_id, e.name);
    }
  });
}

std::vector<PosedCamera> ReadPosedCameras(std::istream& in, const std::string& name) {
  std::vector<PosedCamera> cameras;
  std::set<std::string> seen;
  internal::LineReader reader(in, name);
  std::string_view line;
  while (reader.NextData(&line)) {
    internal::Fields f(reader, line);
    PosedCamera c;
    c.name = std::string(f.Token("the image name"));
    const int w = f.Integer<int>("the width");
    const int h = f.Integer<int>("the height");
    const double fx = f.Double("fx"), fy = f.Double("fy"), cx = f.Double("cx"), cy = f.Double("cy");
    if (f.Double("skew") != 0) reader.Fail("non-zero skew is not supported");
    const double qw = f.Double("qw"), qx = f.Double("qx"), qy = f.Double("qy"), qz = f.Double("qz");
    const double tx = f.Double("tx"), ty = f.Double("ty"), tz = f.Double("tz");
    f.ExpectEnd("tz");
    c.camera = {CameraModel::kPinhole, w, h, fx, fy, cx, cy};
    if (std::string problem = c.camera.Validate(); !problem.empty()) reader.Fail(problem);
    if (std::string problem = internal::MakeRotation(qw, qx, qy, qz, &c.cam_from_world.rotation);
        !problem.empty()) {
      reader.Fail(problem);
    }
    c.cam_from_world.translation = {tx, ty, tz};
    if (!seen.insert(c.name).second) reader.Fail("image '" + c.name + "' is listed twice");
    cameras.push_back(std::move(c));
  }
  return cameras;
}

std::vector<PosedCamera> ReadPosedCameras(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) ThrowInputError(path, "cannot open camera list");
  return ReadPosedCameras(in, path.string());
}

void WritePosedCameras(const std::vector<PosedCamera>& cameras, const std::filesystem::path& path) {
  WriteFileAtomically(path, [&](std::ostream& out) {
    out << "# name w h fx fy cx cy skew qw qx qy qz tx ty tz (world-to-camera, OpenCV pixels)\n";
    for (const PosedCamera& c : cameras) {
      const Eigen::Quaterniond& q = c.cam_from_world.rotation;
      const Eigen::Vector3d& t = c.cam_from_world.translation;
      out << fmt::format(
          "{} {} {} {:.17g} {:.17g} {:.17g} {:.17g} 0 {:.17g} {:.17g} {:.17g} "
          "{:.17g} {:.17g} {:.17g} {:.17g}\n",
          c.name, c.camera.width, c.camera.height, c.camera.fx, c.camera.fy, c.camera.cx,
          c.camera.cy, q.w(), q.x(), q.y(), q.z(), t.x(), t.y(), t.z());
    }
  });
}

bool HasNoDataLines(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return false;
  internal::LineReader reader(in, path.string());
  std::string_view line;
  return !reader.NextData(&line);
}

}  // namespace sextant
