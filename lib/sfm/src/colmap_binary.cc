// COLMAP binary models (cameras.bin, images.bin, points3D.bin), little-endian as COLMAP writes
// them on every platform it supports.
#include <fmt/format.h>

#include <climits>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "binary_io.h"
#include "colmap_common.h"
#include "sextant/core/atomic_file.h"
#include "sextant/core/error.h"
#include "sextant/core/pixel_convention.h"
#include "sextant/sfm/colmap.h"

namespace sextant {
namespace {

using internal::BinaryReader;
using internal::WriteLittleEndian;

// Smallest size of each record, to refuse counts that cannot fit in the file.
constexpr std::uint64_t kMinCameraBytes = 4 + 4 + 8 + 8 + 3 * 8;
constexpr std::uint64_t kMinImageBytes = 4 + 7 * 8 + 4 + 1 + 8;
constexpr std::uint64_t kPoint2DBytes = 8 + 8 + 8;
constexpr std::uint64_t kMinPoint3DBytes = 8 + 3 * 8 + 3 + 8 + 8;
constexpr std::uint64_t kTrackElementBytes = 4 + 4;

std::ifstream OpenBinary(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) ThrowInputError(path, "cannot open for reading");
  return in;
}

int ReadImageSide(BinaryReader& reader, std::string_view what) {
  const std::uint64_t at = reader.offset();
  const auto value = reader.Read<std::uint64_t>(what);
  if (value == 0 || value > static_cast<std::uint64_t>(INT_MAX)) {
    reader.Fail(at, fmt::format("expected a positive {}, got {}", what, value));
  }
  return static_cast<int>(value);
}

}  // namespace

void ReadColmapCamerasBinary(std::istream& in, const std::string& name, Reconstruction* rec) {
  BinaryReader reader(in, name);
  const std::uint64_t count = reader.ReadCount("the number of cameras", kMinCameraBytes);
  for (std::uint64_t i = 0; i < count; ++i) {
    const std::uint64_t start = reader.offset();
    const auto id = reader.Read<std::uint32_t>("camera_id");
    const std::uint64_t model_at = reader.offset();
    const auto model_id = reader.Read<std::int32_t>("model_id");
    const std::optional<CameraModel> model = CameraModelFromColmapId(model_id);
    if (!model) {
      const std::string_view model_name = ColmapModelNameOfId(model_id);
      reader.Fail(model_at,
                  model_name.empty()
                      ? fmt::format("camera {}: unknown camera model id {}; expected one of {}", id,
                                    model_id, CameraModelList())
                      : fmt::format("camera {}: {}", id, UnsupportedCameraModelText(model_name)));
    }
    const int width = ReadImageSide(reader, "width");
    const int height = ReadImageSide(reader, "height");
    std::vector<double> params(static_cast<std::size_t>(CameraModelNumParams(*model)));
    for (double& p : params) p = reader.ReadFinite("a camera parameter");
    Camera camera;
    try {
      camera = Camera::FromColmap(*model, width, height, params);
    } catch (const InputError& e) {
      reader.Fail(start, fmt::format("camera {}: {}", id, e.what()));
    }
    if (!rec->cameras.emplace(id, camera).second) {
      reader.Fail(start, fmt::format("camera {} appears twice", id));
    }
  }
  reader.ExpectEnd("the last camera");
}

void ReadColmapImagesBinary(std::istream& in, const std::string& name, Reconstruction* rec) {
  BinaryReader reader(in, name);
  const std::uint64_t count = reader.ReadCount("the number of images", kMinImageBytes);
  for (std::uint64_t i = 0; i < count; ++i) {
    const std::uint64_t start = reader.offset();
    Image image;
    image.id = reader.Read<std::uint32_t>("image_id");
    const double qw = reader.ReadFinite("qw");
    const double qx = reader.ReadFinite("qx");
    const double qy = reader.ReadFinite("qy");
    const double qz = reader.ReadFinite("qz");
    if (const std::string problem =
            internal::MakeRotation(qw, qx, qy, qz, &image.cam_from_world.rotation);
        !problem.empty()) {
      reader.Fail(start, fmt::format("image {}: {}", image.id, problem));
    }
    for (int k = 0; k < 3; ++k) image.cam_from_world.translation[k] = reader.ReadFinite("t");
    image.camera_id = reader.Read<std::uint32_t>("camera_id");
    image.name = reader.ReadCString("the image name");
    const std::uint64_t num_points = reader.ReadCount(
        "the number of 2D points of image " + std::to_string(image.id), kPoint2DBytes);
    image.points2d.resize(num_points);
    for (Point2D& point : image.points2d) {
      point.xy.x() = PixelFromColmap(reader.ReadFinite("a 2D point's x"));
      point.xy.y() = PixelFromColmap(reader.ReadFinite("a 2D point's y"));
      const std::uint64_t id_at = reader.offset();
      const auto id = reader.Read<std::uint64_t>("a 2D point's point3D_id");
      if (id == internal::kColmapInvalidPoint3D) {
        point.point3d_id = -1;
      } else if (id > internal::kMaxPoint3DId) {
        reader.Fail(id_at, fmt::format("point3D_id {} is too large", id));
      } else {
        point.point3d_id = static_cast<std::int64_t>(id);
      }
    }
    const std::uint32_t id = image.id;
    if (!rec->images.emplace(id, std::move(image)).second) {
      reader.Fail(start, fmt::format("image {} appears twice", id));
    }
  }
  reader.ExpectEnd("the last image");
}

void ReadColmapPoints3DBinary(std::istream& in, const std::string& name, Reconstruction* rec) {
  BinaryReader reader(in, name);
  const std::uint64_t count = reader.ReadCount("the number of points", kMinPoint3DBytes);
  rec->points.reserve(rec->points.size() + count);
  for (std::uint64_t i = 0; i < count; ++i) {
    const std::uint64_t start = reader.offset();
    Point3D point;
    point.id = reader.Read<std::uint64_t>("point3D_id");
    if (point.id > internal::kMaxPoint3DId) {
      reader.Fail(start, fmt::format("point3D_id {} is too large", point.id));
    }
    for (int k = 0; k < 3; ++k) point.xyz[k] = reader.ReadFinite("a point coordinate");
    for (int k = 0; k < 3; ++k) point.rgb[k] = reader.Read<std::uint8_t>("a point color");
    point.error = reader.ReadFinite("the point error");
    const std::uint64_t length = reader.ReadCount(
        "the track length of point " + std::to_string(point.id), kTrackElementBytes);
    point.track.resize(length);
    for (TrackElement& element : point.track) {
      element.image_id = reader.Read<std::uint32_t>("a track image_id");
      element.point2d_idx = reader.Read<std::uint32_t>("a track point2D_idx");
    }
    rec->points.push_back(std::move(point));
  }
  reader.ExpectEnd("the last point");
}

Reconstruction ReadColmapBinary(const std::filesystem::path& dir) {
  Reconstruction rec;
  {
    const std::filesystem::path path = dir / "cameras.bin";
    std::ifstream in = OpenBinary(path);
    ReadColmapCamerasBinary(in, path.string(), &rec);
  }
  {
    const std::filesystem::path path = dir / "images.bin";
    std::ifstream in = OpenBinary(path);
    ReadColmapImagesBinary(in, path.string(), &rec);
  }
  {
    const std::filesystem::path path = dir / "points3D.bin";
    std::ifstream in = OpenBinary(path);
    ReadColmapPoints3DBinary(in, path.string(), &rec);
  }
  rec.source = "colmap-binary " + dir.string();
  CheckColmapConsistency(rec, dir.string());
  return rec;
}

void WriteColmapBinary(const Reconstruction& rec, const std::filesystem::path& dir) {
  internal::CreateModelDir(dir);
  WriteFileAtomically(dir / "cameras.bin", [&](std::ostream& out) {
    WriteLittleEndian<std::uint64_t>(out, rec.cameras.size());
    for (const auto& [id, camera] : rec.cameras) {
      WriteLittleEndian<std::uint32_t>(out, id);
      WriteLittleEndian<std::int32_t>(out, CameraModelColmapId(camera.model));
      WriteLittleEndian<std::uint64_t>(out, static_cast<std::uint64_t>(camera.width));
      WriteLittleEndian<std::uint64_t>(out, static_cast<std::uint64_t>(camera.height));
      for (double p : camera.ToColmapParams()) WriteLittleEndian<double>(out, p);
    }
  });
  WriteFileAtomically(dir / "images.bin", [&](std::ostream& out) {
    WriteLittleEndian<std::uint64_t>(out, rec.images.size());
    for (const auto& [id, image] : rec.images) {
      const Eigen::Quaterniond& q = image.cam_from_world.rotation;
      WriteLittleEndian<std::uint32_t>(out, id);
      for (double v : {q.w(), q.x(), q.y(), q.z()}) WriteLittleEndian<double>(out, v);
      for (int k = 0; k < 3; ++k)
        WriteLittleEndian<double>(out, image.cam_from_world.translation[k]);
      WriteLittleEndian<std::uint32_t>(out, image.camera_id);
      out.write(image.name.c_str(), static_cast<std::streamsize>(image.name.size() + 1));
      WriteLittleEndian<std::uint64_t>(out, image.points2d.size());
      for (const Point2D& p : image.points2d) {
        WriteLittleEndian<double>(out, ColmapFromPixel(p.xy.x()));
        WriteLittleEndian<double>(out, ColmapFromPixel(p.xy.y()));
        WriteLittleEndian<std::uint64_t>(out, p.point3d_id < 0
                                                  ? internal::kColmapInvalidPoint3D
                                                  : static_cast<std::uint64_t>(p.point3d_id));
      }
    }
  });
  WriteFileAtomically(dir / "points3D.bin", [&](std::ostream& out) {
    WriteLittleEndian<std::uint64_t>(out, rec.points.size());
    for (const Point3D& p : rec.points) {
      WriteLittleEndian<std::uint64_t>(out, p.id);
      for (int k = 0; k < 3; ++k) WriteLittleEndian<double>(out, p.xyz[k]);
      for (int k = 0; k < 3; ++k) WriteLittleEndian<std::uint8_t>(out, p.rgb[k]);
      WriteLittleEndian<double>(out, p.error);
      WriteLittleEndian<std::uint64_t>(out, p.track.size());
      for (const TrackElement& e : p.track) {
        WriteLittleEndian<std::uint32_t>(out, e.image_id);
        WriteLittleEndian<std::uint32_t>(out, e.point2d_idx);
      }
    }
  });
}

}  // namespace sextant
