#include "sextant/reconstruct/alignment.h"

#include <fmt/format.h>

#include <cmath>
#include <map>
#include <numeric>

#include "sextant/core/alignment.h"
#include "sextant/core/error.h"
#include "sextant/evaluation/pose_error.h"
#include "sextant/evaluation/rotation_scale.h"
#include "sextant/evaluation/tum_trajectory.h"

namespace sextant::reconstruct {

namespace fs = std::filesystem;

void ApplySimilarity(double scale, const Eigen::Matrix3d& rotation,
                     const Eigen::Vector3d& translation, Reconstruction* model) {
  Similarity3 sim;
  sim.scale = scale;
  sim.rotation = Eigen::Quaterniond(rotation).normalized();
  sim.translation = translation;
  for (Point3D& p : model->points) p.xyz = scale * (rotation * p.xyz) + translation;
  for (auto& [id, image] : model->images)
    image.cam_from_world = sim.TransformPose(image.cam_from_world);
  for (Eigen::Vector3d& n : model->normals) n = rotation * n;
}

AlignmentResult AlignToTrajectory(const fs::path& poses, const std::vector<SelectedFrame>& frames,
                                  Reconstruction* model) {
  std::vector<TimedPose> truth = ReadTumTrajectory(poses);
  std::sort(truth.begin(), truth.end(),
            [](const TimedPose& a, const TimedPose& b) { return a.timestamp < b.timestamp; });
  std::map<std::string, double> time_of;
  for (const SelectedFrame& f : frames) {
    if (f.timestamp) time_of[f.name] = *f.timestamp;
  }
  std::vector<TimedPose> estimates;
  std::vector<const Image*> images;
  for (const auto& [id, image] : model->images) {
    const auto it = time_of.find(image.name);
    if (it == time_of.end()) continue;
    estimates.push_back({it->second, image.cam_from_world});
    images.push_back(&image);
  }
  const std::vector<int> match = AssociateByTime(estimates, truth, 0.01);
  std::vector<Eigen::Vector3d> estimated, known;
  std::vector<Rigid3> estimated_poses, known_poses;
  // Time order, for the turns between neighbouring frames.
  std::vector<std::size_t> order(match.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return estimates[a].timestamp < estimates[b].timestamp;
  });
  for (const std::size_t i : order) {
    if (match[i] < 0) continue;
    estimated_poses.push_back(estimates[i].cam_from_world);
    known_poses.push_back(truth[static_cast<std::size_t>(match[i])].cam_from_world);
    estimated.push_back(estimated_poses.back().Centre());
    known.push_back(known_poses.back().Centre());
  }
  if (estimated.size() < 3) {
    ThrowInputError(poses, fmt::format("only {} registered images have a pose here (by timestamp, "
                                       "within 10 ms); aligning needs 3",
                                       estimated.size()));
  }
  const Similarity3 sim = AlignPoses(estimated_poses, known_poses);
  ApplySimilarity(sim.scale, sim.rotation.toRotationMatrix(), sim.translation, model);
  AlignmentResult result;
  result.method = "poses " + poses.string();
  result.matched = estimated.size();
  result.scale = sim.scale;
  double sum = 0;
  for (std::size_t i = 0; i < estimated.size(); ++i) {
    const double r =
        (sim.scale * (sim.rotation * estimated[i]) + sim.translation - known[i]).norm();
    sum += r * r;
    result.max_residual_m = std::max(result.max_residual_m, r);
  }
  result.rms_residual_m = std::sqrt(sum / static_cast<double>(estimated.size()));
  double rotation_sum = 0;
  for (std::size_t i = 0; i < estimated.size(); ++i) {
    const double angle =
        ComparePoses(sim.TransformPose(estimated_poses[i]), known_poses[i]).rotation_deg;
    rotation_sum += angle * angle;
    result.max_residual_deg = std::max(result.max_residual_deg, angle);
  }
  result.rms_residual_deg = std::sqrt(rotation_sum / static_cast<double>(estimated.size()));
  const RotationScale turns = MeasureRotationScale(estimated_poses, known_poses);
  result.pan_tilt_scale = turns.pan_tilt;
  result.roll_scale = turns.roll;
  result.turn_pairs = turns.pairs;
  return result;
}

AlignmentResult ScaleToDistance(const std::string& a, const std::string& b, double metres,
                                Reconstruction* model) {
  const Image* image_a = model->FindImageByName(a);
  const Image* image_b = model->FindImageByName(b);
  for (auto [name, image] : {std::pair{&a, image_a}, {&b, image_b}}) {
    if (image == nullptr) {
      throw InputError("--scale-from distance: image " + *name + " is not registered in the model");
    }
  }
  const double distance =
      (image_a->cam_from_world.Centre() - image_b->cam_from_world.Centre()).norm();
  if (!(distance > 1e-12)) {
    throw InputError("--scale-from distance: " + a + " and " + b + " have the same centre");
  }
  AlignmentResult result;
  result.method = "distance " + a + "," + b;
  result.matched = 2;
  result.scale = metres / distance;
  ApplySimilarity(result.scale, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(), model);
  return result;
}

}  // namespace sextant::reconstruct
