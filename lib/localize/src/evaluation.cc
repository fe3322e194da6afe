#include "sextant/localize/evaluation.h"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <sstream>

#include "sextant/core/atomic_file.h"
#include "sextant/core/error.h"
#include "sextant/core/text_parse.h"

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

PoseError ComparePoses(const Rigid3& estimated, const Rigid3& truth) {
  PoseError e;
  const Eigen::Matrix3d R =
      truth.rotation.toRotationMatrix() * estimated.rotation.toRotationMatrix().transpose();
  e.rotation_deg = std::acos(std::clamp((R.trace() - 1) / 2, -1.0, 1.0)) * 180 / M_PI;
  e.translation_relative =
      (truth.translation - estimated.translation).norm() / estimated.translation.norm();
  e.centre_m = (truth.Centre() - estimated.Centre()).norm();
  return e;
}

Rigid3 Similarity3::TransformPose(const Rigid3& cam_from_world) const {
  // x_world' = s R x_world + t, so x_cam = R_c (R^T (x' - t) / s) + t_c; scale the camera's
  // translation to the new units.
  const Eigen::Quaterniond r = cam_from_world.rotation * rotation.conjugate();
  const Eigen::Vector3d t = scale * cam_from_world.translation - r * translation;
  return {r.normalized(), t};
}

Similarity3 AlignCentres(const std::vector<Eigen::Vector3d>& estimated,
                         const std::vector<Eigen::Vector3d>& truth) {
  if (estimated.size() != truth.size() || estimated.size() < 3) {
    throw InputError("Sim(3) alignment needs 3 or more registered images with ground truth");
  }
  Eigen::Matrix3Xd from(3, estimated.size()), to(3, truth.size());
  for (std::size_t i = 0; i < estimated.size(); ++i) {
    from.col(static_cast<Eigen::Index>(i)) = estimated[i];
    to.col(static_cast<Eigen::Index>(i)) = truth[i];
  }
  const Eigen::Matrix4d T = Eigen::umeyama(from, to, true);
  Similarity3 s;
  const Eigen::Matrix3d sR = T.topLeftCorner<3, 3>();
  s.scale = std::cbrt(sR.determinant());
  if (!(s.scale > 0) || !std::isfinite(s.scale)) {
    throw InputError("Sim(3) alignment failed: the camera centres are degenerate");
  }
  s.rotation = Eigen::Quaterniond(sR / s.scale).normalized();
  s.translation = T.topRightCorner<3, 1>();
  return s;
}

}  // namespace sextant
