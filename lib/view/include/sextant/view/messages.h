// The JSON messages of `sextant view`'s channels and their JSON Schemas: Foxglove's well-known
// schemas where one fits (foxglove.PoseInFrame, foxglove.PosesInFrame, foxglove.PointCloud), so
// that Foxglove's 3D panel shows them, and sextant's own for the rich pose and the status.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "sextant/core/rigid3.h"
#include "sextant/dds/samples.h"
#include "sextant/dds/subscriber.h"

namespace sextant::view {

inline constexpr std::string_view kPoseInFrameSchemaName = "foxglove.PoseInFrame";
inline constexpr std::string_view kPosesInFrameSchemaName = "foxglove.PosesInFrame";
inline constexpr std::string_view kPointCloudSchemaName = "foxglove.PointCloud";
inline constexpr std::string_view kCameraPoseSchemaName = "sextant.CameraPose";
inline constexpr std::string_view kStatusSchemaName = "sextant.Status";

// JSON Schema text for each schema name above.
std::string PoseInFrameSchema();
std::string PosesInFrameSchema();
std::string PointCloudSchema();
std::string CameraPoseSchema();
std::string StatusSchema();

struct StampedPose {
  std::int64_t stamp_ns = 0;
  Rigid3 world_from_cam;
};

std::string PoseInFrameJson(const dds::ReceivedPose& pose);
std::string PosesInFrameJson(std::string_view frame_id, std::int64_t stamp_ns,
                             std::span<const StampedPose> poses);
// xyz: x, y, z float32 per point, in frame_id.
std::string PointCloudJson(std::string_view frame_id, std::int64_t stamp_ns,
                           std::span<const float> xyz);
std::string CameraPoseJson(const dds::ReceivedPose& pose);
std::string StatusJson(std::string_view camera, std::int64_t stamp_ns,
                       const dds::StatusSample& status);

}  // namespace sextant::view
