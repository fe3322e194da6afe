#include "sextant/sfm/posed_cameras.h"

#include <fmt/format.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "sextant/core/atomic_file.h"
#include "sextant/core/error.h"

namespace sextant {

std::vector<PosedCamera> ReadPosedCameras(std::istream& in, const std::string& name) {
  std::vector<PosedCamera> cameras;
  std::set<std::string> seen;
  std::string line;
  std::size_t number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[0] == '#') continue;
    std::istringstream s(line);
    PosedCamera c;
    int w = 0, h = 0;
    double fx, fy, cx, cy, skew, qw, qx, qy, qz, tx, ty, tz;
    if (!(s >> c.name >> w >> h >> fx >> fy >> cx >> cy >> skew >> qw >> qx >> qy >> qz >> tx >>
          ty >> tz)) {
      ThrowInputError(name, number, "expected 'name w h fx fy cx cy skew qw qx qy qz tx ty tz'");
    }
    std::string extra;
    if (s >> extra) ThrowInputError(name, number, "unexpected text after tz: '" + extra + "'");
    for (double v : {fx, fy, cx, cy, skew, qw, qx, qy, qz, tx, ty, tz}) {
      if (!std::isfinite(v)) ThrowInputError(name, number, "value is not finite");
    }
    if (skew != 0) ThrowInputError(name, number, "non-zero skew is not supported");
    c.camera = {CameraModel::kPinhole, w, h, fx, fy, cx, cy};
    if (std::string problem = c.camera.Validate(); !problem.empty()) {
      ThrowInputError(name, number, problem);
    }
    const Eigen::Quaterniond q(qw, qx, qy, qz);
    if (!(q.norm() > 1e-9)) ThrowInputError(name, number, "quaternion has zero norm");
    c.cam_from_world = {q.normalized(), {tx, ty, tz}};
    if (!seen.insert(c.name).second) {
      ThrowInputError(name, number, "image '" + c.name + "' is listed twice");
    }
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

}  // namespace sextant
