#include "sextant/evaluation/tum_trajectory.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <fstream>
#include <string_view>

#include "sextant/core/atomic_file.h"
#include "sextant/core/error.h"
#include "sextant/internal/text_parse.h"

namespace sextant {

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

std::vector<Rigid3> ReadWorldFromCam(const std::filesystem::path& path) {
  std::vector<Rigid3> poses;
  for (const TimedPose& p : ReadTumTrajectory(path)) poses.push_back(p.cam_from_world.Inverse());
  return poses;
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

}  // namespace sextant
