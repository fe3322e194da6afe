// The cameras of a capture: the default camera, look-at poses, the training and query views
// around the table, the hand-held video trajectory and the rig's body on it.
#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Geometry>

#include "sextant/synth/dataset.h"
#include "sextant/synth/random.h"

namespace sextant::synth {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

Eigen::Vector3d Spherical(double azimuth, double elevation, double distance) {
  return distance * Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth),
                                    std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
}

// 0.5 (1 - cos) over [start, start + duration]: a bump whose slope is zero at both ends, so
// the trajectory stays smooth through a fast turn.
double Bump(double t, double start, double duration) {
  if (t <= start || t >= start + duration) return 0;
  return 0.5 * (1 - std::cos(2 * kPi * (t - start) / duration));
}

}  // namespace

Camera DefaultCamera(int width, int height) {
  Camera c;
  c.model = CameraModel::kPinhole;
  c.width = width;
  c.height = height;
  c.fx = c.fy = 525.0 * width / 640.0;
  c.cx = (width - 1) / 2.0;
  c.cy = (height - 1) / 2.0;
  return c;
}

Rigid3 LookAt(const Eigen::Vector3d& centre, const Eigen::Vector3d& target, double roll) {
  const Eigen::Vector3d z = (target - centre).normalized();
  Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ());
  // Looking straight down: pick image right along world x.
  x = x.norm() > 1e-9 ? x.normalized() : Eigen::Vector3d::UnitX();
  const Eigen::Vector3d y = z.cross(x);  // image down: world z points up in the image
  Eigen::Matrix3d world_from_cam;
  world_from_cam << x, y, z;
  world_from_cam = world_from_cam * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).matrix();
  Rigid3 cam_from_world;
  cam_from_world.rotation = Eigen::Quaterniond(world_from_cam.transpose()).normalized();
  cam_from_world.translation = -(cam_from_world.rotation * centre);
  return cam_from_world;
}

namespace {

// Views spread evenly in azimuth around the table, each drawn within these ranges.
struct ViewSpread {
  double azimuth_offset;  // in azimuth steps: 0 starts at azimuth 0, 0.5 half a step later
  double azimuth_jitter;  // in azimuth steps, +-
  double min_elevation_deg, max_elevation_deg;
  double min_distance, max_distance;  // metres from the look-at point
  Eigen::Vector3d target_range;       // look-at point in [-x, x] x [-y, y] x [0, z], metres
  double roll;                        // radians, +-
};

std::vector<Rigid3> ViewsAround(int count, Rng rng, const ViewSpread& v) {
  std::vector<Rigid3> poses;
  const double step = 2 * kPi / std::max(count, 1);
  const Eigen::Vector3d& t = v.target_range;
  for (int i = 0; i < count; ++i) {
    const double azimuth =
        (i + v.azimuth_offset) * step + rng.Uniform(-v.azimuth_jitter, v.azimuth_jitter) * step;
    const double elevation = rng.Uniform(v.min_elevation_deg, v.max_elevation_deg) * kDeg;
    const double distance = rng.Uniform(v.min_distance, v.max_distance);
    const Eigen::Vector3d target =
        RandomVector(rng, {-t.x(), t.x()}, {-t.y(), t.y()}, {0.0, t.z()});
    poses.push_back(LookAt(target + Spherical(azimuth, elevation, distance), target,
                           rng.Uniform(-v.roll, v.roll)));
  }
  return poses;
}

}  // namespace

std::vector<Rigid3> TrainingPoses(int count, std::uint64_t seed) {
  return ViewsAround(count, Rng(HashMix(seed, 0x7a1)),
                     {0, 0.25, 35, 65, 0.8, 1.0, {0.06, 0.04, 0.05}, 0.08});
}

std::vector<Rigid3> QueryPoses(int count, std::uint64_t seed) {
  return ViewsAround(count, Rng(HashMix(seed, 0x9e7)),
                     {0.5, 0.3, 30, 70, 0.7, 1.05, {0.1, 0.07, 0.06}, 0.12});
}

HandheldTrajectory::HandheldTrajectory(std::uint64_t seed, double duration, double turn_speed) {
  Rng rng(HashMix(seed, 0x71de0));
  for (double& p : phase_) p = rng.Uniform(0, 2 * kPi);
  azimuth0_ = rng.Uniform(0, 2 * kPi);
  direction_ = rng.Bernoulli(0.5) ? 1.0 : -1.0;
  for (double t = rng.Uniform(1.0, 2.5);;) {
    const double d = rng.Uniform(0.4, 0.6) / turn_speed;
    if (t + d > duration) break;
    const double sign = rng.Bernoulli(0.5) ? 1 : -1;
    const double pan = sign * rng.Uniform(20, 35) * kDeg;
    turns_.push_back({t, d, pan, rng.Uniform(-8, 8) * kDeg});
    t += d + rng.Uniform(2.0, 4.0);
  }
}

Rigid3 HandheldTrajectory::At(double t) const {
  const double* f = phase_;
  const double azimuth = azimuth0_ + direction_ * (0.16 * t + 0.12 * std::sin(0.5 * t + f[0]));
  const double elevation = (50 + 8 * std::sin(0.4 * t + f[1])) * kDeg;
  const double distance = 0.85 + 0.08 * std::sin(0.3 * t + f[2]);
  const Eigen::Vector3d target(0.07 * std::sin(0.45 * t + f[3]), 0.05 * std::sin(0.55 * t + f[4]),
                               0.03);
  // Hand shake: millimetres at a few hertz.
  const double w = 2 * kPi;
  const Eigen::Vector3d shake =
      0.002 * Eigen::Vector3d(std::sin(w * 1.3 * t + f[5]), std::sin(w * 1.7 * t + f[6]),
                              std::sin(w * 2.3 * t + f[7])) +
      Eigen::Vector3d::Constant(0.001 * std::sin(w * 4.1 * t + f[8]));
  const double roll = 0.03 * std::sin(0.7 * t + f[9]) + 0.004 * std::sin(w * 3.1 * t + f[10]);
  const Eigen::Vector3d centre = target + Spherical(azimuth, elevation, distance) + shake;
  double pan = 0, tilt = 0.003 * std::sin(w * 2.7 * t + f[11]);
  for (const Turn& turn : turns_) {
    const double b = Bump(t, turn.start, turn.duration);
    pan += turn.pan * b;
    tilt += turn.tilt * b;
  }
  const Rigid3 base = LookAt(centre, target, roll);
  // Pan about the world vertical and tilt about the camera's x axis, both at the camera centre.
  const Eigen::Quaterniond world_from_cam =
      Eigen::Quaterniond(Eigen::AngleAxisd(pan, Eigen::Vector3d::UnitZ())) *
      base.rotation.conjugate() *
      Eigen::Quaterniond(Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitX()));
  Rigid3 pose;
  pose.rotation = world_from_cam.conjugate().normalized();
  pose.translation = -(pose.rotation * centre);
  return pose;
}

Rigid3 RigTrajectory::WorldFromBody(double t) const {
  // The hand's camera as if mounted on the body looking 50 degrees down: the walk's mean.
  static const Rigid3 cam_from_body =
      MountCamera(Eigen::Vector3d::Zero(), 0, 50 * kDeg, 0).Inverse();
  return hand_.At(t).Inverse() * cam_from_body;
}

std::vector<Rigid3> RigTrainingBodies(int count, std::uint64_t seed) {
  Rng rng(HashMix(seed, 0x819b0d));
  std::vector<Rigid3> bodies;
  const double step = 2 * kPi / std::max(count, 1);
  for (int i = 0; i < count; ++i) {
    // One draw a statement: the order of a call's arguments is unspecified.
    const double azimuth = (i + rng.Uniform(-0.25, 0.25)) * step;
    const double distance = rng.Uniform(0.45, 0.65);
    const double height = rng.Uniform(0.6, 0.76);
    const double heading = azimuth + kPi + rng.Uniform(-20, 20) * kDeg;
    const double pitch = rng.Uniform(-8, 8) * kDeg;
    const double roll = rng.Uniform(-4, 4) * kDeg;
    Rigid3 world_from_body;
    world_from_body.rotation = (Eigen::AngleAxisd(heading, Eigen::Vector3d::UnitZ()) *
                                Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                                Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                                   .normalized();
    world_from_body.translation =
        Eigen::Vector3d(distance * std::cos(azimuth), distance * std::sin(azimuth), height);
    bodies.push_back(world_from_body);
  }
  return bodies;
}

}  // namespace sextant::synth
