#include "convert.h"

#include <bit>
#include <cstring>

namespace sextant::dds::internal {

void ToWire(std::int64_t stamp_ns, wire_time::Time_* time) {
  constexpr std::int64_t kBillion = 1'000'000'000;
  std::int64_t sec = stamp_ns / kBillion;
  std::int64_t nanosec = stamp_ns % kBillion;
  if (nanosec < 0) --sec, nanosec += kBillion;  // nanosec is unsigned: floor the seconds
  time->sec(static_cast<std::int32_t>(sec));
  time->nanosec(static_cast<std::uint32_t>(nanosec));
}

std::int64_t FromWire(const wire_time::Time_& time) {
  return static_cast<std::int64_t>(time.sec()) * 1'000'000'000 +
         static_cast<std::int64_t>(time.nanosec());
}

void ToWire(const Rigid3& world_from_cam, wire_geometry::Pose_* pose) {
  pose->position().x(world_from_cam.translation.x());
  pose->position().y(world_from_cam.translation.y());
  pose->position().z(world_from_cam.translation.z());
  pose->orientation().x(world_from_cam.rotation.x());
  pose->orientation().y(world_from_cam.rotation.y());
  pose->orientation().z(world_from_cam.rotation.z());
  pose->orientation().w(world_from_cam.rotation.w());
}

Rigid3 FromWire(const wire_geometry::Pose_& pose) {
  Rigid3 r;
  r.translation = {pose.position().x(), pose.position().y(), pose.position().z()};
  r.rotation = Eigen::Quaterniond(pose.orientation().w(), pose.orientation().x(),
                                  pose.orientation().y(), pose.orientation().z());
  return r;
}

void ToWire(const Rigid3& parent_from_child, wire_geometry::Transform_* transform) {
  transform->translation().x(parent_from_child.translation.x());
  transform->translation().y(parent_from_child.translation.y());
  transform->translation().z(parent_from_child.translation.z());
  transform->rotation().x(parent_from_child.rotation.x());
  transform->rotation().y(parent_from_child.rotation.y());
  transform->rotation().z(parent_from_child.rotation.z());
  transform->rotation().w(parent_from_child.rotation.w());
}

Rigid3 FromWire(const wire_geometry::Transform_& transform) {
  Rigid3 r;
  r.translation = {transform.translation().x(), transform.translation().y(),
                   transform.translation().z()};
  r.rotation = Eigen::Quaterniond(transform.rotation().w(), transform.rotation().x(),
                                  transform.rotation().y(), transform.rotation().z());
  return r;
}

void ToWire(const DiagnosticsSample& sample, diagnostic_msgs::msg::dds_::DiagnosticArray_* array) {
  ToWire(sample.stamp_ns, &array->header().stamp());
  array->status().resize(1);
  diagnostic_msgs::msg::dds_::DiagnosticStatus_& status = array->status()[0];
  status.level(static_cast<std::uint8_t>(sample.level));
  status.name(sample.name);
  status.message(sample.message);
  status.hardware_id(sample.hardware_id);
  status.values().resize(sample.values.size());
  for (std::size_t i = 0; i < sample.values.size(); ++i) {
    status.values()[i].key(sample.values[i].first);
    status.values()[i].value(sample.values[i].second);
  }
}

void ToWire(const std::vector<Eigen::Vector3d>& points,
            sensor_msgs::msg::dds_::PointCloud2_* cloud) {
  static_assert(std::endian::native == std::endian::little, "PointCloud2 is written little-endian");
  constexpr std::uint8_t kFloat32 = 7;  // sensor_msgs/PointField FLOAT32
  cloud->fields().resize(3);
  const char* names[3] = {"x", "y", "z"};
  for (std::size_t i = 0; i < 3; ++i) {
    cloud->fields()[i].name(names[i]);
    cloud->fields()[i].offset(static_cast<std::uint32_t>(4 * i));
    cloud->fields()[i].datatype(kFloat32);
    cloud->fields()[i].count(1);
  }
  constexpr std::uint32_t kPointStep = 12;
  cloud->height(1);
  cloud->width(static_cast<std::uint32_t>(points.size()));
  cloud->is_bigendian(false);
  cloud->point_step(kPointStep);
  cloud->row_step(static_cast<std::uint32_t>(kPointStep * points.size()));
  cloud->is_dense(true);
  std::vector<std::uint8_t>& data = cloud->data();
  data.resize(kPointStep * points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3f p = points[i].cast<float>();
    std::memcpy(data.data() + kPointStep * i, p.data(), kPointStep);
  }
}

void ToWire(const Matrix6d& covariance, std::array<double, 36>* row_major) {
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 6; ++c)
      (*row_major)[static_cast<std::size_t>(r * 6 + c)] = covariance(r, c);
  }
}

Matrix6d FromWire(const std::array<double, 36>& row_major) {
  Matrix6d m;
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 6; ++c) m(r, c) = row_major[static_cast<std::size_t>(r * 6 + c)];
  }
  return m;
}

void ToWire(const PoseSample& sample, wire::CameraPose_* pose) {
  pose->frame(sample.frame);
  ToWire(sample.stamp_ns, &pose->stamp());
  pose->source_time_s(sample.source_time_s);
  ToWire(sample.world_from_cam, &pose->pose());
  ToWire(sample.covariance, &pose->covariance());
  pose->inliers(sample.inliers);
  pose->matches(sample.matches);
  pose->keypoints(sample.keypoints);
  pose->rms_px(sample.rms_px);
  pose->state(static_cast<std::uint8_t>(sample.state));
  pose->mode(sample.mode);
  wire::StageLatencies_& latency = pose->latency();
  latency.queue_ms(sample.latency.queue_ms);
  latency.extract_ms(sample.latency.extract_ms);
  latency.match_ms(sample.latency.match_ms);
  latency.pose_ms(sample.latency.pose_ms);
  latency.total_ms(sample.latency.total_ms);
}

PoseSample FromWire(const wire::CameraPose_& pose) {
  PoseSample s;
  s.frame = pose.frame();
  s.stamp_ns = FromWire(pose.stamp());
  s.source_time_s = pose.source_time_s();
  s.world_from_cam = FromWire(pose.pose());
  s.covariance = FromWire(pose.covariance());
  s.inliers = pose.inliers();
  s.matches = pose.matches();
  s.keypoints = pose.keypoints();
  s.rms_px = pose.rms_px();
  // An unknown state from a newer publisher reads as lost rather than as a valid pose.
  s.state = pose.state() <= static_cast<std::uint8_t>(TrackingState::kLost)
                ? static_cast<TrackingState>(pose.state())
                : TrackingState::kLost;
  s.mode = pose.mode();
  const wire::StageLatencies_& latency = pose.latency();
  s.latency = {latency.queue_ms(), latency.extract_ms(), latency.match_ms(), latency.pose_ms(),
               latency.total_ms()};
  return s;
}

void ToWire(const StatusSample& status, wire::Status_* w) {
  w->state(status.state);
  w->stalled_stage(status.stalled_stage);
  w->map_path(status.map_path);
  w->map_id(status.map_id);
  w->source(status.source);
  w->fps(status.fps);
  w->frames_captured(status.frames_captured);
  w->poses_published(status.poses_published);
  for (std::size_t i = 0; i < status.drops.size(); ++i) w->drops()[i] = status.drops[i];
  w->skipped_frames(status.skipped_frames);
  w->uptime_s(status.uptime_s);
  w->message(status.message);
  w->pending_map_id(status.pending_map_id);
  w->map_loading(status.map_loading);
}

StatusSample FromWire(const wire::Status_& w) {
  StatusSample s;
  s.state = w.state();
  s.stalled_stage = w.stalled_stage();
  s.map_path = w.map_path();
  s.map_id = w.map_id();
  s.source = w.source();
  s.message = w.message();
  s.pending_map_id = w.pending_map_id();
  s.map_loading = w.map_loading();
  s.fps = w.fps();
  s.uptime_s = w.uptime_s();
  s.frames_captured = w.frames_captured();
  s.poses_published = w.poses_published();
  s.skipped_frames = w.skipped_frames();
  for (std::size_t i = 0; i < s.drops.size(); ++i) s.drops[i] = w.drops()[i];
  return s;
}

}  // namespace sextant::dds::internal
