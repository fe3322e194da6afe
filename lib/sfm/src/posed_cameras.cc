#include "sextant/sfm/posed_cameras.h"

#include <fmt/format.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "sextant/core/atomic_file.h"
#include "sextant/core/error.h"
#include "sextant/internal/text_parse.h"

namespace sextant {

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

}  // namespace sextant
