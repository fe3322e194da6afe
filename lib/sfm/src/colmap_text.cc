// COLMAP text models: cameras.txt, images.txt (two lines per image), points3D.txt.
#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "colmap_common.h"
#include "sextant/core/atomic_file.h"
#include "sextant/core/error.h"
#include "sextant/core/pixel_convention.h"
#include "sextant/internal/text_parse.h"
#include "sextant/sfm/colmap.h"

namespace sextant {
namespace {

using internal::Fields;
using internal::LineReader;

std::ifstream OpenText(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) ThrowInputError(path, "cannot open for reading");
  return in;
}

}  // namespace

void ReadColmapCamerasText(std::istream& in, const std::string& name, Reconstruction* rec) {
  LineReader reader(in, name);
  std::string_view line;
  while (reader.NextData(&line)) {
    Fields fields(reader, line);
    const auto id = fields.Integer<std::uint32_t>("CAMERA_ID");
    const std::string_view model_name = fields.Token("MODEL");
    const std::optional<CameraModel> model = CameraModelFromName(model_name);
    if (!model) {
      reader.Fail(UnsupportedCameraModelText(model_name));
    }
    const auto width = fields.Integer<int>("WIDTH");
    const auto height = fields.Integer<int>("HEIGHT");
    if (width <= 0 || height <= 0) {
      reader.Fail(fmt::format("expected a positive WIDTH and HEIGHT, got {}x{}", width, height));
    }
    std::vector<double> params;
    while (!fields.AtEnd()) params.push_back(fields.Double("PARAMS[]"));
    Camera camera;
    try {
      camera = Camera::FromColmap(*model, width, height, params);
    } catch (const InputError& e) {
      reader.Fail(fmt::format("camera {}: {}", id, e.what()));
    }
    if (!rec->cameras.emplace(id, camera).second) {
      reader.Fail(fmt::format("camera {} appears twice", id));
    }
  }
}

void ReadColmapImagesText(std::istream& in, const std::string& name, Reconstruction* rec) {
  LineReader reader(in, name);
  std::string_view line;
  while (reader.NextData(&line)) {
    Image image;
    {
      Fields fields(reader, line);
      image.id = fields.Integer<std::uint32_t>("IMAGE_ID");
      const double qw = fields.Double("QW");
      const double qx = fields.Double("QX");
      const double qy = fields.Double("QY");
      const double qz = fields.Double("QZ");
      image.cam_from_world.translation.x() = fields.Double("TX");
      image.cam_from_world.translation.y() = fields.Double("TY");
      image.cam_from_world.translation.z() = fields.Double("TZ");
      image.camera_id = fields.Integer<std::uint32_t>("CAMERA_ID");
      image.name = std::string(fields.Rest("NAME"));
      if (const std::string problem =
              internal::MakeRotation(qw, qx, qy, qz, &image.cam_from_world.rotation);
          !problem.empty()) {
        reader.Fail(fmt::format("image {}: {} (QW QX QY QZ = {} {} {} {})", image.id, problem, qw,
                                qx, qy, qz));
      }
    }
    // The second line (POINTS2D) may be empty, or missing at the very end of the file.
    if (reader.NextRaw(&line)) {
      Fields fields(reader, line);
      if (fields.Remaining() % 3 != 0) {
        reader.Fail(
            fmt::format("expected POINTS2D[] as X Y POINT3D_ID triples for image {}, got {} values",
                        image.id, fields.Remaining()));
      }
      image.points2d.reserve(fields.Remaining() / 3);
      while (!fields.AtEnd()) {
        Point2D point;
        point.xy.x() = PixelFromColmap(fields.Double("X"));
        point.xy.y() = PixelFromColmap(fields.Double("Y"));
        point.point3d_id = fields.Integer<std::int64_t>("POINT3D_ID");
        if (point.point3d_id < -1) {
          reader.Fail(fmt::format("expected POINT3D_ID >= 0 or -1, got {}", point.point3d_id));
        }
        image.points2d.push_back(point);
      }
    }
    const std::uint32_t id = image.id;
    if (!rec->images.emplace(id, std::move(image)).second) {
      reader.Fail(fmt::format("image {} appears twice", id));
    }
  }
}

void ReadColmapPoints3DText(std::istream& in, const std::string& name, Reconstruction* rec) {
  LineReader reader(in, name);
  std::string_view line;
  while (reader.NextData(&line)) {
    Fields fields(reader, line);
    Point3D point;
    point.id = fields.Integer<std::uint64_t>("POINT3D_ID");
    if (point.id > internal::kMaxPoint3DId) {
      reader.Fail(fmt::format("POINT3D_ID {} is too large (at most {})", point.id,
                              internal::kMaxPoint3DId));
    }
    point.xyz.x() = fields.Double("X");
    point.xyz.y() = fields.Double("Y");
    point.xyz.z() = fields.Double("Z");
    point.rgb.x() = fields.Integer<std::uint8_t>("R (0-255)");
    point.rgb.y() = fields.Integer<std::uint8_t>("G (0-255)");
    point.rgb.z() = fields.Integer<std::uint8_t>("B (0-255)");
    point.error = fields.Double("ERROR");
    if (fields.Remaining() % 2 != 0) {
      reader.Fail(
          fmt::format("expected TRACK[] as IMAGE_ID POINT2D_IDX pairs for point {}", point.id));
    }
    point.track.reserve(fields.Remaining() / 2);
    while (!fields.AtEnd()) {
      TrackElement element;
      element.image_id = fields.Integer<std::uint32_t>("IMAGE_ID");
      element.point2d_idx = fields.Integer<std::uint32_t>("POINT2D_IDX");
      point.track.push_back(element);
    }
    rec->points.push_back(std::move(point));
  }
}

Reconstruction ReadColmapText(const std::filesystem::path& dir) {
  Reconstruction rec;
  {
    const std::filesystem::path path = dir / "cameras.txt";
    std::ifstream in = OpenText(path);
    ReadColmapCamerasText(in, path.string(), &rec);
  }
  {
    const std::filesystem::path path = dir / "images.txt";
    std::ifstream in = OpenText(path);
    ReadColmapImagesText(in, path.string(), &rec);
  }
  {
    const std::filesystem::path path = dir / "points3D.txt";
    std::ifstream in = OpenText(path);
    ReadColmapPoints3DText(in, path.string(), &rec);
  }
  rec.source = "colmap-text " + dir.string();
  CheckColmapConsistency(rec, dir.string());
  return rec;
}

void WriteColmapText(const Reconstruction& rec, const std::filesystem::path& dir) {
  internal::CreateModelDir(dir);
  WriteFileAtomically(dir / "cameras.txt", [&](std::ostream& out) {
    out << "# Camera list with one line of data per camera:\n"
           "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
        << "# Number of cameras: " << rec.cameras.size() << "\n";
    for (const auto& [id, camera] : rec.cameras) {
      out << fmt::format("{} {} {} {}", id, CameraModelName(camera.model), camera.width,
                         camera.height);
      for (double p : camera.ToColmapParams()) out << fmt::format(" {}", p);
      out << "\n";
    }
  });
  WriteFileAtomically(dir / "images.txt", [&](std::ostream& out) {
    out << "# Image list with two lines of data per image:\n"
           "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
           "#   POINTS2D[] as (X, Y, POINT3D_ID)\n"
        << "# Number of images: " << rec.images.size() << "\n";
    std::string line;
    for (const auto& [id, image] : rec.images) {
      const Eigen::Quaterniond& q = image.cam_from_world.rotation;
      const Eigen::Vector3d& t = image.cam_from_world.translation;
      out << fmt::format("{} {} {} {} {} {} {} {} {} {}\n", id, q.w(), q.x(), q.y(), q.z(), t.x(),
                         t.y(), t.z(), image.camera_id, image.name);
      line.clear();
      for (const Point2D& p : image.points2d) {
        if (!line.empty()) line += ' ';
        fmt::format_to(std::back_inserter(line), "{} {} {}", ColmapFromPixel(p.xy.x()),
                       ColmapFromPixel(p.xy.y()), p.point3d_id);
      }
      out << line << "\n";
    }
  });
  WriteFileAtomically(dir / "points3D.txt", [&](std::ostream& out) {
    out << "# 3D point list with one line of data per point:\n"
           "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n"
        << "# Number of points: " << rec.points.size() << "\n";
    for (const Point3D& p : rec.points) {
      out << fmt::format("{} {} {} {} {} {} {} {}", p.id, p.xyz.x(), p.xyz.y(), p.xyz.z(),
                         p.rgb.x(), p.rgb.y(), p.rgb.z(), p.error);
      for (const TrackElement& e : p.track) out << fmt::format(" {} {}", e.image_id, e.point2d_idx);
      out << "\n";
    }
  });
}

}  // namespace sextant
