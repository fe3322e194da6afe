#include "sextant/calibration/writers.h"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "sextant/core/atomic_file.h"
#include "sextant/core/error.h"
#include "sextant/core/intrinsics.h"

namespace sextant::calibration {

std::string IntrinsicsYaml(const CalibrationReport& report) {
  const Camera& c = report.camera;
  std::string yaml = fmt::format(
      "# sextant calibrate: {}x{} images, board {}, {} views, {} model, RMS reprojection error "
      "{:.3f} px.\n"
      "# sextantd's intrinsics section (OpenCV's pixel convention, for this image size): paste\n"
      "# it over the one in its configuration.\n"
      "intrinsics:\n  model: {}\n",
      c.width, c.height, report.board.ToString(), report.views.size(), LensModelName(report.model),
      report.rms_px, CameraModelName(IntrinsicsForm(c.model)));
  // In the model's own order: fx fy cx cy, then its distortion terms.
  const std::map<std::string, double> fields = IntrinsicsFields(c);
  for (const std::string& name : IntrinsicsFieldNames(c)) {
    yaml += fmt::format("  {}: {:.12g}\n", name, fields.at(name));
  }
  return yaml;
}

std::string ReportJson(const CalibrationReport& report) {
  const Camera& c = report.camera;
  nlohmann::json views = nlohmann::json::array();
  for (const CalibratedView& v : report.views) {
    views.push_back({{"name", v.name},
                     {"rms_px", v.rms_px},
                     {"sharpness", v.sharpness},
                     {"corners", v.corners}});
  }
  nlohmann::json fits = nlohmann::json::array();
  for (const LensFit& f : report.fits) {
    nlohmann::json fit = {{"lens", LensModelName(f.model)}, {"ok", f.ok}};
    if (f.ok) {
      fit["model"] = CameraModelName(IntrinsicsForm(f.camera.model));
      fit["rms_px"] = f.rms_px;
      fit["free_parameters"] = f.free_parameters;
      fit["intrinsics"] = IntrinsicsFields(f.camera);
      fit["std_dev"] = f.std_dev;
      fit["intrinsics_argument"] = FormatIntrinsics(f.camera);
    } else {
      fit["failure"] = f.failure;
    }
    fits.push_back(fit);
  }
  const nlohmann::json j = {
      {"board", report.board.ToString()},
      {"image_size", {{"width", c.width}, {"height", c.height}}},
      {"lens", LensModelName(report.model)},
      {"model", CameraModelName(IntrinsicsForm(c.model))},
      {"intrinsics", IntrinsicsFields(c)},
      {"std_dev", report.std_dev},
      {"intrinsics_argument", FormatIntrinsics(c)},
      {"pixel_convention", "opencv: the centre of the top-left pixel is (0, 0)"},
      {"rms_px", report.rms_px},
      {"choice", report.choice},
      {"fits", fits},
      {"frames",
       {{"read", report.frames_read},
        {"unreadable", report.frames_unreadable},
        {"with_board", report.frames_with_board},
        {"blurred", report.selection.blurred},
        {"near_duplicate", report.selection.duplicate},
        {"over_max_frames", report.selection.over_cap},
        {"kept", report.views.size()}}},
      {"coverage", report.coverage},
      {"views", views}};
  return j.dump(2) + "\n";
}

void WriteCalibration(const CalibrationReport& report, const std::filesystem::path& folder) {
  std::error_code error;
  std::filesystem::create_directories(folder, error);
  if (error) throw IoError("cannot create folder " + folder.string() + ": " + error.message());
  const auto write = [&](const char* name, const std::string& text) {
    WriteFileAtomically(folder / name, [&](std::ostream& out) { out << text; });
  };
  write("intrinsics.yaml", IntrinsicsYaml(report));
  write("intrinsics.txt", FormatIntrinsics(report.camera) + "\n");
  write("calibration.json", ReportJson(report));
}

}  // namespace sextant::calibration
