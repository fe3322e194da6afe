// Model-folder detection and the cross-reference check shared by both COLMAP formats.
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <filesystem>
#include <string>
#include <system_error>
#include <unordered_map>
#include <vector>

#include "colmap_common.h"
#include "sextant/core/error.h"
#include "sextant/sfm/colmap.h"

namespace sextant {
namespace {

namespace fs = std::filesystem;

constexpr std::array<const char*, 3> kBinaryFiles = {"cameras.bin", "images.bin", "points3D.bin"};
constexpr std::array<const char*, 3> kTextFiles = {"cameras.txt", "images.txt", "points3D.txt"};

// How many of the three files are in `dir`, and the names of the missing ones.
int CountPresent(const fs::path& dir, const std::array<const char*, 3>& files,
                 std::string* missing) {
  int present = 0;
  for (const char* file : files) {
    std::error_code ec;
    if (fs::is_regular_file(dir / file, ec)) {
      ++present;
    } else {
      if (!missing->empty()) *missing += ", ";
      *missing += file;
    }
  }
  return present;
}

bool IsDir(const fs::path& path) {
  std::error_code ec;
  return fs::is_directory(path, ec);
}

}  // namespace

namespace internal {

void CreateModelDir(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !IsDir(dir)) {
    throw IoError(fmt::format("cannot create the model folder {}: {}", dir.string(),
                              ec ? ec.message() : "not a folder"));
  }
}

}  // namespace internal

// Reads `dir` when it holds a whole model; false when it holds none of the files.
static bool ReadModelFiles(const fs::path& dir, Reconstruction* rec) {
  std::string missing_bin, missing_txt;
  const int num_bin = CountPresent(dir, kBinaryFiles, &missing_bin);
  const int num_txt = CountPresent(dir, kTextFiles, &missing_txt);
  if (num_bin == 3) {
    *rec = ReadColmapBinary(dir);
  } else if (num_txt == 3) {
    *rec = ReadColmapText(dir);
  } else if (num_bin > 0) {
    ThrowInputError(dir, "incomplete binary COLMAP model: missing " + missing_bin);
  } else if (num_txt > 0) {
    ThrowInputError(dir, "incomplete text COLMAP model: missing " + missing_txt);
  } else {
    return false;
  }
  return true;
}

Reconstruction ReadColmap(const fs::path& dir) {
  if (!IsDir(dir)) ThrowInputError(dir, "no such folder (expected a COLMAP model folder)");
  Reconstruction rec;
  if (ReadModelFiles(dir, &rec)) return rec;

  // A parent folder: sparse_bin/ wins over sparse_txt/ (same model, faster to read); 0/ (COLMAP's
  // mapper output) must be alone, as it is a different model.
  const bool has_bin = IsDir(dir / "sparse_bin");
  const bool has_txt = IsDir(dir / "sparse_txt");
  const bool has_zero = IsDir(dir / "0");
  if (has_zero && (has_bin || has_txt)) {
    ThrowInputError(dir, "holds both 0/ and sparse_bin/ or sparse_txt/; name the model folder");
  }
  const fs::path sub = has_bin ? dir / "sparse_bin" : has_txt ? dir / "sparse_txt" : dir / "0";
  if ((has_bin || has_txt || has_zero) && ReadModelFiles(sub, &rec)) return rec;
  if (has_bin || has_txt || has_zero) {
    ThrowInputError(sub,
                    "no COLMAP model: expected cameras.bin, images.bin, points3D.bin or "
                    "cameras.txt, images.txt, points3D.txt");
  }
  ThrowInputError(dir,
                  "no COLMAP model: expected cameras.bin, images.bin, points3D.bin or cameras.txt, "
                  "images.txt, points3D.txt, or a folder sparse_bin/, sparse_txt/ or 0/");
}

void CheckColmapConsistency(const Reconstruction& rec, const std::string& name) {
  for (const auto& [id, image] : rec.images) {
    if (!rec.cameras.contains(image.camera_id)) {
      ThrowInputError(name, fmt::format("image {} ({}) refers to camera {}, which is not in the "
                                        "cameras",
                                        id, image.name, image.camera_id));
    }
  }

  std::unordered_map<std::uint64_t, std::size_t> index_of_point;
  index_of_point.reserve(rec.points.size());
  for (std::size_t i = 0; i < rec.points.size(); ++i) {
    if (!index_of_point.emplace(rec.points[i].id, i).second) {
      ThrowInputError(name, fmt::format("point {} appears twice", rec.points[i].id));
    }
  }

  // Each track element must name an existing 2D point that names the point back, and no 2D point
  // may be claimed twice; with the count below, tracks and 2D points then match one to one.
  std::unordered_map<std::uint32_t, std::vector<bool>> claimed;
  std::size_t num_track_elements = 0;
  for (const Point3D& point : rec.points) {
    for (const TrackElement& element : point.track) {
      const auto image = rec.images.find(element.image_id);
      if (image == rec.images.end()) {
        ThrowInputError(name, fmt::format("the track of point {} names image {}, which is not in "
                                          "the images",
                                          point.id, element.image_id));
      }
      const std::vector<Point2D>& points2d = image->second.points2d;
      if (element.point2d_idx >= points2d.size()) {
        ThrowInputError(
            name, fmt::format("the track of point {} names 2D point {} of image {}, "
                              "which has only {} 2D points",
                              point.id, element.point2d_idx, element.image_id, points2d.size()));
      }
      const Point2D& point2d = points2d[element.point2d_idx];
      if (point2d.point3d_id != static_cast<std::int64_t>(point.id)) {
        ThrowInputError(
            name, fmt::format("the track of point {} names 2D point {} of image {}, "
                              "which refers to point {} instead",
                              point.id, element.point2d_idx, element.image_id, point2d.point3d_id));
      }
      std::vector<bool>& seen = claimed[element.image_id];
      if (seen.empty()) seen.resize(points2d.size(), false);
      if (seen[element.point2d_idx]) {
        ThrowInputError(name, fmt::format("2D point {} of image {} is in a track twice",
                                          element.point2d_idx, element.image_id));
      }
      seen[element.point2d_idx] = true;
      ++num_track_elements;
    }
  }

  std::size_t num_referring = 0;
  for (const auto& [id, image] : rec.images) {
    for (std::size_t i = 0; i < image.points2d.size(); ++i) {
      const std::int64_t point3d_id = image.points2d[i].point3d_id;
      if (point3d_id < 0) continue;
      if (!index_of_point.contains(static_cast<std::uint64_t>(point3d_id))) {
        ThrowInputError(name, fmt::format("2D point {} of image {} refers to point {}, which is "
                                          "not in the points",
                                          i, id, point3d_id));
      }
      ++num_referring;
    }
  }
  if (num_referring != num_track_elements) {
    // Some 2D point names an existing point whose track does not list it; find it for the message.
    for (const auto& [id, image] : rec.images) {
      const auto seen = claimed.find(id);
      for (std::size_t i = 0; i < image.points2d.size(); ++i) {
        const bool listed = seen != claimed.end() && seen->second[i];
        if (image.points2d[i].point3d_id >= 0 && !listed) {
          ThrowInputError(name, fmt::format("2D point {} of image {} refers to point {}, whose "
                                            "track does not list it",
                                            i, id, image.points2d[i].point3d_id));
        }
      }
    }
  }
}

}  // namespace sextant
