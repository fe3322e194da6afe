// Bundler v0.3 (bundle.out + list.txt).
//
// Bundler camera: P = R X + t, looking down -z with y up; p = -P / P.z; pixel = f r(p) p with
// r(p) = 1 + k1 |p|^2 + k2 |p|^4, relative to the image centre, y up. Sextant's camera flips y and
// z: R' = diag(1,-1,-1) R, t' = diag(1,-1,-1) t, so x_cam / z_cam = (p.x, -p.y), and a RADIAL
// camera with fx = fy = f reproduces the same pixel.
//
// Pixel origin: Bundler's pipeline loads keys (ImageData::LoadKeys) as x_b = x - 0.5 (w - 1),
// y_b = 0.5 (h - 1) - y from Lowe's keypoints, whose integer coordinates are pixel centres, which
// puts the image corners at (+-w/2, +-h/2) as its documentation says. In Sextant's convention the
// principal point is therefore ((w - 1) / 2, (h - 1) / 2) and a Bundler coordinate maps to
// u = x_b + (w - 1) / 2, v = (h - 1) / 2 - y_b.
#include "sextant/sfm/bundler.h"

#include <fmt/format.h>

#include <Eigen/Geometry>

#include <cstdint>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "image_size.h"
#include "sextant/core/error.h"
#include "sextant/internal/text_parse.h"

namespace sextant {
namespace {

namespace fs = std::filesystem;
using internal::TokenReader;

std::vector<std::string> ReadListTxt(std::istream& in, const std::string& list_name) {
  internal::LineReader reader(in, list_name);
  std::vector<std::string> names;
  std::string_view line;
  while (reader.NextRaw(&line)) {
    internal::Fields fields(reader, line);
    if (fields.AtEnd()) continue;  // blank lines (often at the end) name no image
    names.emplace_back(fields.Token("an image name"));
  }
  return names;
}

struct BundlerCamera {
  double f = 0, k1 = 0, k2 = 0;
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
};

BundlerCamera ReadCamera(TokenReader& tokens, std::uint64_t index) {
  BundlerCamera c;
  const std::string what = fmt::format("camera {}: ", index);
  c.f = tokens.Double(what + "f");
  c.k1 = tokens.Double(what + "k1");
  c.k2 = tokens.Double(what + "k2");
  for (int r = 0; r < 3; ++r) {
    for (int col = 0; col < 3; ++col) c.R(r, col) = tokens.Double(what + "an element of R");
  }
  for (int k = 0; k < 3; ++k) c.t[k] = tokens.Double(what + "an element of t");
  if (c.f < 0) tokens.Fail(fmt::format("camera {}: expected f >= 0, got {}", index, c.f));
  if (c.f > 0) {
    const double orthogonality = (c.R * c.R.transpose() - Eigen::Matrix3d::Identity()).norm();
    if (orthogonality > 1e-4 || c.R.determinant() <= 0) {
      tokens.Fail(fmt::format("camera {}: R is not a rotation (|R R^T - I| = {:.3g}, det {:.3g})",
                              index, orthogonality, c.R.determinant()));
    }
  }
  return c;
}

}  // namespace

Reconstruction ReadBundler(const fs::path& bundle_out, const fs::path& list_txt,
                           const fs::path& image_dir) {
  std::ifstream list(list_txt);
  if (!list) ThrowInputError(list_txt, "cannot open for reading");
  std::ifstream in(bundle_out);
  if (!in) ThrowInputError(bundle_out, "cannot open for reading");
  return ReadBundler(in, bundle_out.string(), list, list_txt.string(),
                     [&](std::uint64_t camera, const std::string& name) {
                       const fs::path path = image_dir / name;
                       const auto size = internal::ReadImageSize(path);
                       if (!size) {
                         ThrowInputError(path, fmt::format("cannot read the image of camera {} to "
                                                           "get its size (bundle.out does not "
                                                           "record it)",
                                                           camera));
                       }
                       return size;
                     });
}

Reconstruction ReadBundler(std::istream& in, const std::string& bundle_name, std::istream& list_txt,
                           const std::string& list_name, const ImageSizeLookup& image_size) {
  const std::vector<std::string> names = ReadListTxt(list_txt, list_name);
  TokenReader tokens(in, bundle_name);
  const std::string_view header = internal::Trim(tokens.Line("the header '# Bundle file v0.3'"));
  if (!header.starts_with("# Bundle file v0.3")) {
    tokens.Fail("expected the header '# Bundle file v0.3', got " + internal::Quote(header));
  }
  const auto num_cameras = tokens.Integer<std::uint64_t>("the number of cameras");
  const auto num_points = tokens.Integer<std::uint64_t>("the number of points");
  if (num_cameras > names.size()) {
    tokens.Fail(fmt::format("{} cameras, but {} names only {} images", num_cameras, list_name,
                            names.size()));
  }

  Reconstruction rec;
  rec.source = "bundler " + bundle_name;
  const Eigen::Matrix3d flip = Eigen::Vector3d(1, -1, -1).asDiagonal();
  std::vector<bool> registered(num_cameras, false);  // bounded by the names of list.txt
  for (std::uint64_t i = 0; i < num_cameras; ++i) {
    const BundlerCamera c = ReadCamera(tokens, i);
    if (c.f == 0) continue;  // not registered by Bundler
    registered[i] = true;
    const auto size = image_size(i, names[i]);
    if (!size) {
      tokens.Fail(
          fmt::format("camera {}: no size for its image '{}' (bundle.out does not "
                      "record it)",
                      i, names[i]));
    }
    Camera camera;
    camera.model = CameraModel::kRadial;
    camera.width = size->first;
    camera.height = size->second;
    camera.fx = camera.fy = c.f;
    camera.cx = 0.5 * (camera.width - 1);
    camera.cy = 0.5 * (camera.height - 1);
    camera.k1 = c.k1;
    camera.k2 = c.k2;
    if (const std::string problem = camera.Validate(); !problem.empty()) {
      tokens.Fail(fmt::format("camera {}: {}", i, problem));
    }
    const auto id = static_cast<std::uint32_t>(i + 1);
    Image image;
    image.id = id;
    image.camera_id = id;
    image.name = names[i];
    image.cam_from_world.rotation = Eigen::Quaterniond(flip * c.R).normalized();
    image.cam_from_world.translation = flip * c.t;
    rec.cameras.emplace(id, camera);
    rec.images.emplace(id, std::move(image));
  }

  for (std::uint64_t i = 0; i < num_points; ++i) {
    Point3D point;
    point.id = i + 1;
    const std::string what = fmt::format("point {}: ", i);
    for (int k = 0; k < 3; ++k) point.xyz[k] = tokens.Double(what + "a coordinate");
    for (int k = 0; k < 3; ++k) {
      const auto value = tokens.Integer<int>(what + "a color value (0-255)");
      if (value < 0 || value > 255) {
        tokens.Fail(fmt::format("point {}: expected a color value 0-255, got {}", i, value));
      }
      point.rgb[k] = static_cast<std::uint8_t>(value);
    }
    const auto num_views = tokens.Integer<std::uint64_t>(what + "the length of the view list");
    for (std::uint64_t v = 0; v < num_views; ++v) {
      const auto camera = tokens.Integer<std::uint64_t>(what + "a view's camera index");
      tokens.Integer<std::int64_t>(what + "a view's key index");
      const double x = tokens.Double(what + "a view's x");
      const double y = tokens.Double(what + "a view's y");
      if (camera >= num_cameras) {
        tokens.Fail(fmt::format("point {}: view names camera {}, but there are {} cameras", i,
                                camera, num_cameras));
      }
      if (!registered[camera]) continue;
      const auto image_id = static_cast<std::uint32_t>(camera + 1);
      Image& image = rec.images.at(image_id);
      const Camera& cam = rec.cameras.at(image_id);
      if (image.points2d.size() >= std::numeric_limits<std::uint32_t>::max()) {
        tokens.Fail(fmt::format("camera {} has too many observations", camera));
      }
      Point2D point2d;
      point2d.xy = Eigen::Vector2d(x + cam.cx, cam.cy - y);
      point2d.point3d_id = static_cast<std::int64_t>(point.id);
      point.track.push_back({image_id, static_cast<std::uint32_t>(image.points2d.size())});
      image.points2d.push_back(point2d);
    }
    rec.points.push_back(std::move(point));
  }
  std::string_view extra;
  if (tokens.Next(&extra)) {
    tokens.Fail("unexpected " + internal::Quote(extra) + " after the last point");
  }
  return rec;
}

}  // namespace sextant
