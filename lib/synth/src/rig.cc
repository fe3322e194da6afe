// Rig specs: the built-in rigs, the list form, and their options.
#include "sextant/synth/rig.h"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <numbers>
#include <set>
#include <sstream>

#include "sextant/core/error.h"

namespace sextant::synth {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

std::string Trim(std::string_view text) {
  std::size_t b = 0, e = text.size();
  while (b < e && std::isspace(static_cast<unsigned char>(text[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(text[e - 1]))) --e;
  return std::string(text.substr(b, e - b));
}

std::vector<double> ParseNumbers(const std::string& text, const std::string& camera) {
  std::vector<double> values;
  std::stringstream s(text);
  for (std::string item; std::getline(s, item, ',');) {
    item = Trim(item);
    std::size_t used = 0;
    double v = 0;
    try {
      v = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != item.size() || !std::isfinite(v)) {
      throw InputError(fmt::format("rig: camera {}: '{}' is not a number", camera, item));
    }
    values.push_back(v);
  }
  return values;
}

// A ring of cameras `radius` from the body's centre, each looking out along its radius.
std::vector<RigCamera> Ring(const std::vector<std::pair<std::string, double>>& yaws_deg,
                            double radius, double pitch_deg) {
  std::vector<RigCamera> cameras;
  for (const auto& [name, yaw_deg] : yaws_deg) {
    const double yaw = yaw_deg * kDeg;
    const Eigen::Vector3d centre(radius * std::cos(yaw), radius * std::sin(yaw), 0);
    cameras.push_back({name, MountCamera(centre, yaw, pitch_deg * kDeg, 0)});
  }
  return cameras;
}

}  // namespace

Rigid3 MountCamera(const Eigen::Vector3d& centre, double yaw, double pitch, double roll) {
  // The forward camera: optical z along body x, image right (x) to body -y, image down (y) to
  // body -z. Pitch turns about the body's y, so that a positive pitch looks down.
  Eigen::Matrix3d forward;
  forward << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  const Eigen::Matrix3d base_from_cam =
      Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).matrix() *
      Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()).matrix() * forward *
      Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).matrix();
  Eigen::Quaterniond q = Eigen::Quaterniond(base_from_cam).normalized();
  if (q.w() < 0) q.coeffs() = -q.coeffs();  // one of the two, for readable files
  return {q, centre};
}

std::vector<RigCamera> ParseRig(std::string_view spec) {
  const std::string text = Trim(spec);
  // Outward cameras look a little lower than the stereo pair: each sees floor and walls.
  if (text == "tri") return Ring({{"front", 0}, {"left", 120}, {"right", -120}}, 0.05, 35);
  if (text == "stereo") {
    const double pitch = 45 * kDeg;
    return {{"left", MountCamera({0, 0.06, 0}, 0, pitch, 0)},
            {"right", MountCamera({0, -0.06, 0}, 0, pitch, 0)}};
  }
  std::vector<RigCamera> cameras;
  std::stringstream s(text);
  for (std::string item; std::getline(s, item, ';');) {
    item = Trim(item);
    if (item.empty()) continue;
    const std::size_t colon = item.find(':');
    if (colon == std::string::npos) {
      throw InputError(fmt::format(
          "rig: '{}' is not tri, stereo or NAME:X,Y,Z,YAW,PITCH[,ROLL] (';' between cameras)",
          item));
    }
    const std::string name = Trim(item.substr(0, colon));
    const std::vector<double> v = ParseNumbers(item.substr(colon + 1), name);
    if (v.size() != 5 && v.size() != 6) {
      throw InputError(fmt::format(
          "rig: camera {}: expected X,Y,Z,YAW,PITCH[,ROLL] (metres, degrees), got {} numbers", name,
          v.size()));
    }
    cameras.push_back({name, MountCamera({v[0], v[1], v[2]}, v[3] * kDeg, v[4] * kDeg,
                                         v.size() == 6 ? v[5] * kDeg : 0.0)});
  }
  if (cameras.empty()) throw InputError("rig: no camera in '" + text + "'");
  return cameras;
}

void RigOptions::Check() const {
  std::set<std::string> names;
  for (const RigCamera& c : cameras) {
    // The name is a folder and sextantd's camera name (a topic prefix).
    const bool valid = !c.name.empty() && std::isalpha(static_cast<unsigned char>(c.name[0])) &&
                       std::all_of(c.name.begin(), c.name.end(), [](char ch) {
                         return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_';
                       });
    if (!valid) {
      throw InputError("rig.cameras: name '" + c.name +
                       "' must be a letter, then letters, digits or _");
    }
    if (!names.insert(c.name).second) throw InputError("rig.cameras: two cameras named " + c.name);
  }
  if (train_sets < 0 || train_sets > 1000) throw InputError("rig.train_sets must be in [0, 1000]");
  for (const auto& [name, offset] : offset_s) {
    if (!names.contains(name)) throw InputError("rig.offset_s: no rig camera named " + name);
    if (!(std::abs(offset) <= 60)) throw InputError("rig.offset_s must be in [-60, 60] seconds");
  }
  for (const auto& [name, from] : cover_from_s) {
    if (!names.contains(name)) throw InputError("rig.cover_from_s: no rig camera named " + name);
    if (!std::isfinite(from)) throw InputError("rig.cover_from_s must be finite");
  }
}

}  // namespace sextant::synth
