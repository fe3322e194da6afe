#include "sextant/map_builder/map_build.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdint>

#include "sextant/core/error.h"
#include "sextant/map/map_file.h"
#include "sextant/map_builder/report.h"
#include "sextant/sfm/bundler.h"
#include "sextant/sfm/colmap.h"
#include "sextant/sfm/normals.h"
#include "sextant/sfm/ply.h"

namespace sextant {
namespace {

Reconstruction ReadModel(const std::filesystem::path& sfm, const std::filesystem::path& images) {
  if (sfm.extension() == ".out") {
    return ReadBundler(sfm, sfm.parent_path() / "list.txt", images);
  }
  return ReadColmap(sfm);
}

void LogBuild(const MapBuildJob& job, const MapBuildResult& result) {
  const BuildStatistics& s = result.statistics;
  if (s.model.HasReprojection()) {
    spdlog::info(
        "model: reprojection error median {:.2f} px, mean {:.2f}, p90 {:.2f} over {} "
        "observations; tracks of {:.1f} images on average; th_d {:.2f} px{}",
        s.model.reprojection_median_px, s.model.reprojection_mean_px, s.model.reprojection_p90_px,
        s.model.observations, s.model.track_length_mean, s.th_d,
        job.builder.th_d_from_model ? " (from the model)" : "");
  }
  spdlog::info(
      "{}: {} keypoints from {} points in ({:.1f} %), {} training images; keypoints reproject "
      "within {:.2f} px RMS of their observations; {:.1f} s wall, {:.2f} s of SIFT CPU time "
      "per image",
      job.out.string(), result.map.size(), result.map.points_in,
      100.0 * static_cast<double>(result.map.size()) /
          static_cast<double>(std::max<std::uint64_t>(1, result.map.points_in)),
      s.training_images, result.map.observation_rms_px, s.seconds_total,
      s.cpu_seconds_extraction / static_cast<double>(s.training_images));
  for (const std::string& warning : BuildWarnings(s, result.map.size())) {
    spdlog::warn("{}", warning);
  }
}

}  // namespace

double DefaultMapContrastThreshold(const std::string& implementation) {
  return implementation == kDefaultMapExtractor ? kDefaultMapSextantSiftContrast
                                                : ExtractorOptions{}.contrast_threshold;
}

ExtractorOptions DefaultMapExtractorOptions() {
  ExtractorOptions o;
  o.implementation = kDefaultMapExtractor;
  o.contrast_threshold = DefaultMapContrastThreshold(o.implementation);
  o.sextant_sift.first_octave = kDefaultMapFirstOctave;
  return o;
}

int DefaultMapFirstOctave(int longest_side) {
  return longest_side > kDefaultMapMaxDoubledSide ? 0 : kDefaultMapFirstOctave;
}

void MapBuildJob::Check() const {
  if (normals != "pca" && normals != "view" && normals != "none") {
    throw InputError("map build: normals must be pca, view or none, got '" + normals + "'");
  }
  builder.Check();
  extractor.Check();
}

void BuildMapFile(const MapBuildJob& job) {
  job.Check();
  Reconstruction rec = ReadModel(job.sfm, job.images);
  if (!job.ply.empty()) ReplacePointsWithCloud(ReadPly(job.ply), &rec);
  if (rec.normals.empty() && job.normals != "none") {
    NormalEstimationOptions n;
    n.method = job.normals == "view" ? NormalSource::kViewDirection : NormalSource::kPca;
    EstimateNormals(n, &rec);
  }
  spdlog::info("{}: {} images, {} points, normals: {}", rec.source, rec.images.size(),
               rec.points.size(), NormalSourceName(rec.normal_source));
  ExtractorOptions extractor = job.extractor;
  if (job.first_octave_from_images && extractor.implementation == kSextantSiftName) {
    int longest = 0;
    for (const auto& [id, camera] : rec.cameras) {
      longest = std::max({longest, camera.width, camera.height});
    }
    extractor.sextant_sift.first_octave = DefaultMapFirstOctave(longest);
    spdlog::info("first octave {} for training images of up to {} px{}",
                 extractor.sextant_sift.first_octave, longest,
                 extractor.sextant_sift.first_octave < 0 ? " (doubled)" : "");
  }
  const MapBuildResult result = BuildKeypointMap(rec, job.images, job.builder, extractor);
  WriteMap(result.map, job.out);
  LogBuild(job, result);
  if (!job.report.empty()) {
    WriteBuildReport(result.statistics, job.builder, job.report);
    spdlog::info("report written to {}", job.report.string());
  }
}

}  // namespace sextant
