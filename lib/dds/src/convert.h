// Between Sextant's samples and the generated wire types. Nothing here allocates except the
// Status_ strings.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "sextant.h"  // generated from idl/sextant.idl
#include "sextant/dds/samples.h"

namespace sextant::dds::internal {

namespace wire_time = builtin_interfaces::msg::dds_;
namespace wire_geometry = geometry_msgs::msg::dds_;
namespace wire = sextant::msg::dds_;

void ToWire(std::int64_t stamp_ns, wire_time::Time_* time);
std::int64_t FromWire(const wire_time::Time_& time);

void ToWire(const Rigid3& world_from_cam, wire_geometry::Pose_* pose);
Rigid3 FromWire(const wire_geometry::Pose_& pose);

void ToWire(const Matrix6d& covariance, std::array<double, 36>* row_major);
Matrix6d FromWire(const std::array<double, 36>& row_major);

// A transform as tf2 has it: the child frame's pose in the parent (parent_from_child).
void ToWire(const Rigid3& parent_from_child, wire_geometry::Transform_* transform);
Rigid3 FromWire(const wire_geometry::Transform_& transform);

// A DiagnosticArray of one status; the strings are copied.
void ToWire(const DiagnosticsSample& sample, diagnostic_msgs::msg::dds_::DiagnosticArray_* array);

// x, y, z float32 little-endian points (height 1), dense; the header's stamp is left as it is.
void ToWire(const std::vector<Eigen::Vector3d>& points,
            sensor_msgs::msg::dds_::PointCloud2_* cloud);

// Everything but the camera and frame_id, which the publisher sets once.
void ToWire(const PoseSample& sample, wire::CameraPose_* pose);
PoseSample FromWire(const wire::CameraPose_& pose);

// Everything but the camera.
void ToWire(const StatusSample& status, wire::Status_* wire_status);
StatusSample FromWire(const wire::Status_& wire_status);

}  // namespace sextant::dds::internal
