#include "sextant/calibration/writers.h"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "sextant/core/atomic_file.h"
#include "sextant/core/error.h"
#include "sextant/core/intrinsics.h"

namespace sextant::calibration {

std::string IntrinsicsYaml(const CalibrationReport& report) {
  const Camera& c = report.camera;
  return fmt::format(
      "# sextant calibrate: {}x{} images, board {}, {} views, RMS reprojection error {:.3f} px.\n"
      "# sextantd's intrinsics section (OpenCV's pixel convention, for this image size): paste\n"
      "# it over the one in its configuration.\n"
      "intrinsics:\n"
      "  fx: {:.12g}\n  fy: {:.12g}\n  cx: {:.12g}\n  cy: {:.12g}\n"
      "  k1: {:.12g}\n  k2: {:.12g}\n  p1: {:.12g}\n  p2: {:.12g}\n",
      c.width, c.height, report.board.ToString(), report.views.size(), report.rms_px, c.fx, c.fy,
      c.cx, c.cy, c.k1, c.k2, c.p1, c.p2);
}

std::string ReportJson(const CalibrationReport& report) {
  const Camera& c = report.camera;
  const IntrinsicsUncertainty& u = report.uncertainty;
  nlohmann::json views = nlohmann::json::array();
  for (const CalibratedView& v : report.views) {
    views.push_back({{"name", v.name},
                     {"rms_px", v.rms_px},
                     {"sharpness", v.sharpness},
                     {"corners", v.corners}});
  }
  const nlohmann::json j = {
      {"board", report.board.ToString()},
      {"image_size", {{"width", c.width}, {"height", c.height}}},
      {"model", "OPENCV"},
      {"intrinsics", IntrinsicsFields(c)},
      {"std_dev",
       {{"fx", u.fx},
        {"fy", u.fy},
        {"cx", u.cx},
        {"cy", u.cy},
        {"k1", u.k1},
        {"k2", u.k2},
        {"p1", u.p1},
        {"p2", u.p2}}},
      {"intrinsics_argument", FormatIntrinsics(c)},
      {"pixel_convention", "opencv: the centre of the top-left pixel is (0, 0)"},
      {"rms_px", report.rms_px},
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
