#include "sextant/view/messages.h"

#include <bit>
#include <cstring>
#include <nlohmann/json.hpp>

namespace sextant::view {
namespace {

using nlohmann::json;

constexpr std::uint32_t kFloat32 = 7;  // foxglove.NumericType FLOAT32

json Time(std::int64_t ns) {
  // foxglove.Time: whole seconds and nanoseconds, both non-negative.
  const std::int64_t sec = ns >= 0 ? ns / 1'000'000'000 : (ns + 1) / 1'000'000'000 - 1;
  return {{"sec", sec}, {"nsec", ns - sec * 1'000'000'000}};
}

json Pose(const Rigid3& p) {
  return {
      {"position", {{"x", p.translation.x()}, {"y", p.translation.y()}, {"z", p.translation.z()}}},
      {"orientation",
       {{"x", p.rotation.x()},
        {"y", p.rotation.y()},
        {"z", p.rotation.z()},
        {"w", p.rotation.w()}}}};
}

std::string Base64(const unsigned char* data, std::size_t size) {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((size + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < size; i += 3) {
    const std::uint32_t v =
        (std::uint32_t{data[i]} << 16) | (std::uint32_t{data[i + 1]} << 8) | data[i + 2];
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += kAlphabet[v & 63];
  }
  if (i < size) {
    const bool two = i + 1 < size;
    const std::uint32_t v =
        (std::uint32_t{data[i]} << 16) | (two ? std::uint32_t{data[i + 1]} << 8 : 0u);
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += two ? kAlphabet[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

// JSON Schema pieces.
json Number() { return {{"type", "number"}}; }
json Integer() { return {{"type", "integer"}}; }
json String() { return {{"type", "string"}}; }
json Object(json properties) { return {{"type", "object"}, {"properties", std::move(properties)}}; }
json TimeSchema() { return Object({{"sec", Integer()}, {"nsec", Integer()}}); }
json PoseSchema() {
  return Object({{"position", Object({{"x", Number()}, {"y", Number()}, {"z", Number()}})},
                 {"orientation",
                  Object({{"x", Number()}, {"y", Number()}, {"z", Number()}, {"w", Number()}})}});
}
std::string Titled(std::string_view title, json schema) {
  schema["title"] = title;
  return schema.dump();
}

}  // namespace

std::string PoseInFrameSchema() {
  return Titled(
      kPoseInFrameSchemaName,
      Object({{"timestamp", TimeSchema()}, {"frame_id", String()}, {"pose", PoseSchema()}}));
}

std::string PosesInFrameSchema() {
  return Titled(kPosesInFrameSchemaName,
                Object({{"timestamp", TimeSchema()},
                        {"frame_id", String()},
                        {"poses", {{"type", "array"}, {"items", PoseSchema()}}}}));
}

std::string PointCloudSchema() {
  json field = Object({{"name", String()}, {"offset", Integer()}, {"type", Integer()}});
  return Titled(kPointCloudSchemaName,
                Object({{"timestamp", TimeSchema()},
                        {"frame_id", String()},
                        {"pose", PoseSchema()},
                        {"point_stride", Integer()},
                        {"fields", {{"type", "array"}, {"items", field}}},
                        {"data", {{"type", "string"}, {"contentEncoding", "base64"}}}}));
}

std::string CameraPoseSchema() {
  return Titled(kCameraPoseSchemaName,
                Object({{"timestamp", TimeSchema()},
                        {"camera", String()},
                        {"frame_id", String()},
                        {"frame", Integer()},
                        {"source_time_s", Number()},
                        {"pose", PoseSchema()},
                        {"state", {{"type", "string"}, {"enum", {"ok", "weak", "lost"}}}},
                        {"mode", {{"type", "string"}, {"enum", {"global", "guided"}}}},
                        {"inliers", Integer()},
                        {"matches", Integer()},
                        {"keypoints", Integer()},
                        {"rms_px", Number()},
                        {"latency_ms", Object({{"queue", Number()},
                                               {"extract", Number()},
                                               {"match", Number()},
                                               {"pose", Number()},
                                               {"total", Number()},
                                               {"capture_to_receive", Number()}})}}));
}

std::string StatusSchema() {
  return Titled(kStatusSchemaName, Object({{"timestamp", TimeSchema()},
                                           {"camera", String()},
                                           {"state", String()},
                                           {"stalled_stage", String()},
                                           {"map_id", String()},
                                           {"map_path", String()},
                                           {"pending_map_id", String()},
                                           {"map_loading", {{"type", "boolean"}}},
                                           {"source", String()},
                                           {"message", String()},
                                           {"fps", Number()},
                                           {"uptime_s", Number()},
                                           {"frames_captured", Integer()},
                                           {"poses_published", Integer()},
                                           {"skipped_frames", Integer()},
                                           {"drops", Object({{"capture", Integer()},
                                                             {"extract", Integer()},
                                                             {"locate", Integer()},
                                                             {"publish", Integer()}})}}));
}

std::string PoseInFrameJson(const dds::ReceivedPose& pose) {
  return json{{"timestamp", Time(pose.pose.stamp_ns)},
              {"frame_id", pose.frame_id},
              {"pose", Pose(pose.pose.world_from_cam)}}
      .dump();
}

std::string PosesInFrameJson(std::string_view frame_id, std::int64_t stamp_ns,
                             std::span<const StampedPose> poses) {
  json list = json::array();
  for (const StampedPose& p : poses) list.push_back(Pose(p.world_from_cam));
  return json{{"timestamp", Time(stamp_ns)}, {"frame_id", frame_id}, {"poses", std::move(list)}}
      .dump();
}

std::string PointCloudJson(std::string_view frame_id, std::int64_t stamp_ns,
                           std::span<const float> xyz) {
  const std::size_t points = xyz.size() / 3;
  // foxglove.PointCloud's data is little-endian, as the floats already are here.
  static_assert(std::endian::native == std::endian::little);
  const std::string data =
      Base64(reinterpret_cast<const unsigned char*>(xyz.data()), points * 3 * sizeof(float));
  return json{{"timestamp", Time(stamp_ns)},
              {"frame_id", frame_id},
              {"pose", Pose(Rigid3{})},
              {"point_stride", 3 * sizeof(float)},
              {"fields",
               {{{"name", "x"}, {"offset", 0}, {"type", kFloat32}},
                {{"name", "y"}, {"offset", 4}, {"type", kFloat32}},
                {{"name", "z"}, {"offset", 8}, {"type", kFloat32}}}},
              {"data", data}}
      .dump();
}

std::string CameraPoseJson(const dds::ReceivedPose& r) {
  const dds::PoseSample& p = r.pose;
  const double capture_to_receive_ms =
      1e-6 * static_cast<double>(r.receive_realtime_ns - p.stamp_ns);
  return json{{"timestamp", Time(p.stamp_ns)},
              {"camera", r.camera},
              {"frame_id", r.frame_id},
              {"frame", p.frame},
              {"source_time_s", p.source_time_s},
              {"pose", Pose(p.world_from_cam)},
              {"state", dds::TrackingStateName(p.state)},
              {"mode", p.mode == 1 ? "guided" : "global"},
              {"inliers", p.inliers},
              {"matches", p.matches},
              {"keypoints", p.keypoints},
              {"rms_px", p.rms_px},
              {"latency_ms",
               {{"queue", p.latency.queue_ms},
                {"extract", p.latency.extract_ms},
                {"match", p.latency.match_ms},
                {"pose", p.latency.pose_ms},
                {"total", p.latency.total_ms},
                {"capture_to_receive", capture_to_receive_ms}}}}
      .dump();
}

std::string StatusJson(std::string_view camera, std::int64_t stamp_ns, const dds::StatusSample& s) {
  return json{{"timestamp", Time(stamp_ns)},
              {"camera", camera},
              {"state", s.state},
              {"stalled_stage", s.stalled_stage},
              {"map_id", s.map_id},
              {"map_path", s.map_path},
              {"pending_map_id", s.pending_map_id},
              {"map_loading", s.map_loading},
              {"source", s.source},
              {"message", s.message},
              {"fps", s.fps},
              {"uptime_s", s.uptime_s},
              {"frames_captured", s.frames_captured},
              {"poses_published", s.poses_published},
              {"skipped_frames", s.skipped_frames},
              {"drops",
               {{"capture", s.drops[dds::kDropCapture]},
                {"extract", s.drops[dds::kDropExtract]},
                {"locate", s.drops[dds::kDropLocate]},
                {"publish", s.drops[dds::kDropPublish]}}}}
      .dump();
}

}  // namespace sextant::view
