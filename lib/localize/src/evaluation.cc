#include "sextant/localize/evaluation.h"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <fstream>
#include <sstream>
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

std::vector<TimedPose> ReadTumTrajectory(std::istream& in, const std::string& name) {
  std::vector<TimedPose> poses;
  internal::LineReader reader(in, name);
  std::string_view line;
  while (reader.NextData(&line)) {
    internal::Fields f(reader, line);
    TimedPose p;
    p.timestamp = f.Double("the timestamp");
    const double tx = f.Double("TX"), ty = f.Double("TY"), tz = f.Double("TZ");
    const double qx = f.Double("QX"), qy = f.Double("QY"), qz = f.Double("QZ"), qw = f.Double("QW");
    f.ExpectEnd("QW");
    Rigid3 world_from_cam;
    if (std::string problem = internal::MakeRotation(qw, qx, qy, qz, &world_from_cam.rotation);
        !problem.empty()) {
      reader.Fail(problem);
    }
    world_from_cam.translation = {tx, ty, tz};
    if (!poses.empty() && !(p.timestamp > poses.back().timestamp)) {
      reader.Fail("timestamps must increase");
    }
    p.cam_from_world = world_from_cam.Inverse();
    poses.push_back(p);
  }
  return poses;
}

std::vector<TimedPose> ReadTumTrajectory(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) ThrowInputError(path, "cannot open trajectory");
  return ReadTumTrajectory(in, path.string());
}

void WriteTumTrajectory(const std::vector<TimedPose>& poses, const std::filesystem::path& path) {
  WriteFileAtomically(path, [&](std::ostream& out) {
    out << "# timestamp tx ty tz qx qy qz qw (world_from_cam, TUM RGB-D format)\n";
    for (const TimedPose& p : poses) {
      const Rigid3 w = p.cam_from_world.Inverse();
      out << fmt::format("{:.6f} {:.9f} {:.9f} {:.9f} {:.9f} {:.9f} {:.9f} {:.9f}\n", p.timestamp,
                         w.translation.x(), w.translation.y(), w.translation.z(), w.rotation.x(),
                         w.rotation.y(), w.rotation.z(), w.rotation.w());
    }
  });
}

bool LooksLikeTumTrajectory(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return false;
  internal::LineReader reader(in, path.string());
  std::string_view line;
  if (!reader.NextData(&line)) return false;
  internal::Fields f(reader, line);
  if (f.Remaining() != 8) return false;
  for (int i = 0; i < 8; ++i) {
    double value = 0;
    if (!internal::ParseNumber(f.Token("a number"), &value)) return false;
  }
  return true;
}

bool HasNoDataLines(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return false;
  internal::LineReader reader(in, path.string());
  std::string_view line;
  return !reader.NextData(&line);
}

std::vector<int> AssociateByTime(const std::vector<TimedPose>& estimates,
                                 const std::vector<TimedPose>& truth, double max_difference) {
  std::vector<int> match(estimates.size(), -1);
  for (std::size_t i = 0; i < estimates.size(); ++i) {
    const double t = estimates[i].timestamp;
    const auto it = std::lower_bound(truth.begin(), truth.end(), t,
                                     [](const TimedPose& p, double v) { return p.timestamp < v; });
    double best = max_difference;
    for (auto c : {it, it == truth.begin() ? it : it - 1}) {
      if (c == truth.end()) continue;
      const double d = std::abs(c->timestamp - t);
      if (d <= best) {
        best = d;
        match[i] = static_cast<int>(c - truth.begin());
      }
    }
  }
  return match;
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

Similarity3 AlignPoses(const std::vector<Rigid3>& estimated_cam_from_world,
                       const std::vector<Rigid3>& truth_cam_from_world) {
  const std::size_t n = estimated_cam_from_world.size();
  std::vector<Eigen::Vector3d> estimated(n), truth(n);
  for (std::size_t i = 0; i < n; ++i) {
    estimated[i] = estimated_cam_from_world[i].Centre();
    truth[i] = truth_cam_from_world[i].Centre();
  }
  Similarity3 sim = AlignCentres(estimated, truth);
  // The arm: the true centres' RMS spread, so that orientation and position weigh alike.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& c : truth) mean += c;
  mean /= static_cast<double>(n);
  double spread = 0;
  for (const Eigen::Vector3d& c : truth) spread += (c - mean).squaredNorm();
  const double arm = std::max(std::sqrt(spread / static_cast<double>(n)), 1e-9);
  for (int pass = 0; pass < 2; ++pass) {  // the estimate's arm needs the scale: refine it once
    std::vector<Eigen::Vector3d> from = estimated, to = truth;
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Matrix3d world_from_estimated =
          estimated_cam_from_world[i].rotation.conjugate().toRotationMatrix();
      const Eigen::Matrix3d world_from_true =
          truth_cam_from_world[i].rotation.conjugate().toRotationMatrix();
      for (int axis = 0; axis < 3; ++axis) {
        from.push_back(estimated[i] + arm / sim.scale * world_from_estimated.col(axis));
        to.push_back(truth[i] + arm * world_from_true.col(axis));
      }
    }
    sim = AlignCentres(from, to);
  }
  return sim;
}

SensorOffsetAlignment AlignWithSensorOffset(const std::vector<Rigid3>& estimated_cam_from_world,
                                            const std::vector<Rigid3>& truth_cam_from_world) {
  const std::size_t n = estimated_cam_from_world.size();
  if (truth_cam_from_world.size() != n) {
    throw InputError("sensor offset alignment: as many truths as estimates needed");
  }
  std::vector<Eigen::Vector3d> estimated_centres(n), true_centres(n), targets(n);
  for (std::size_t i = 0; i < n; ++i) {
    estimated_centres[i] = estimated_cam_from_world[i].Centre();
    true_centres[i] = truth_cam_from_world[i].Centre();
  }
  // With truth = offset * estimate (offset = [R | t]), the estimate's centre is the truth's
  // moved by the lever arm: c_est = c_true + R_true^T t.
  SensorOffsetAlignment a;
  Eigen::Vector3d lever = Eigen::Vector3d::Zero();  // t
  // The worlds' translation and the lever arm are solved together (linear least squares), so
  // that the part of the lever arm a translation explains is not traded back and forth slowly:
  // residual s R c_est + t - R_true^T lever - c_true. Its normal matrix depends on the true
  // rotations alone.
  std::vector<Eigen::Matrix<double, 3, 6>> jacobians(n);
  Eigen::Matrix<double, 6, 6> normal = Eigen::Matrix<double, 6, 6>::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    jacobians[i].leftCols<3>().setIdentity();
    jacobians[i].rightCols<3>() = -truth_cam_from_world[i].rotation.conjugate().toRotationMatrix();
    normal += jacobians[i].transpose() * jacobians[i];
  }
  // The lever arm's information once the translation is free (Schur complement): zero when
  // the rotations do not vary, and then there is no lever arm to find.
  const Eigen::Matrix3d lever_information =
      normal.bottomRightCorner<3, 3>() - normal.bottomLeftCorner<3, 3>() *
                                             normal.topLeftCorner<3, 3>().inverse() *
                                             normal.topRightCorner<3, 3>();
  const bool lever_observable =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(lever_information).eigenvalues()(0) >=
      1e-3 * static_cast<double>(n);
  const auto solver = normal.ldlt();
  constexpr int kMaxIterations = 200;
  for (a.iterations = 1; lever_observable && a.iterations <= kMaxIterations; ++a.iterations) {
    for (std::size_t i = 0; i < n; ++i) {
      targets[i] = true_centres[i] + truth_cam_from_world[i].rotation.conjugate() * lever;
    }
    a.world = AlignCentres(estimated_centres, targets);
    Eigen::Matrix<double, 6, 1> rhs = Eigen::Matrix<double, 6, 1>::Zero();
    for (std::size_t i = 0; i < n; ++i) {
      rhs -= jacobians[i].transpose() *
             (a.world.scale * (a.world.rotation * estimated_centres[i]) - true_centres[i]);
    }
    const Eigen::Vector3d next = solver.solve(rhs).tail<3>();
    const bool settled = (next - lever).norm() <= 1e-13 * (1 + next.norm());
    lever = next;
    if (settled) break;
  }
  for (std::size_t i = 0; i < n; ++i) {
    targets[i] = true_centres[i] + truth_cam_from_world[i].rotation.conjugate() * lever;
  }
  a.world = AlignCentres(estimated_centres, targets);
  // The mean rotation (quaternions on one hemisphere, averaged and normalised: the offsets
  // differ by noise only).
  Eigen::Vector4d sum = Eigen::Vector4d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Quaterniond estimated_in_truth =
        a.world.TransformPose(estimated_cam_from_world[i]).rotation;
    Eigen::Vector4d q =
        (truth_cam_from_world[i].rotation * estimated_in_truth.conjugate()).normalized().coeffs();
    if (i > 0 && q.dot(sum) < 0) q = -q;
    sum += q;
  }
  a.truth_from_estimated.rotation = Eigen::Quaterniond(sum).normalized();
  a.truth_from_estimated.translation = lever;
  return a;
}

}  // namespace sextant
