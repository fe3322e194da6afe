// The calibration's outputs, in the forms Sextant's programs take:
//   intrinsics.yaml   sextantd's `intrinsics:` section (config/sextant.yaml) with its model,
//                     to paste in
//   intrinsics.txt    the `--intrinsics` value of `sextant locate`, `sextant map reconstruct`
//                     and `sextant synth` (core's FormatIntrinsics, each value exact enough to
//                     reproduce the camera to 1e-9)
//   calibration.json  everything: board, image size, frame counts, the lens model and why,
//                     every model tried with its error and uncertainties, coverage, per-view
//                     errors
#pragma once

#include <filesystem>
#include <string>

#include "sextant/calibration/calibrate.h"

namespace sextant::calibration {

std::string IntrinsicsYaml(const CalibrationReport& report);
std::string ReportJson(const CalibrationReport& report);

// Writes the three files into `folder` (created when missing), each atomically.
void WriteCalibration(const CalibrationReport& report, const std::filesystem::path& folder);

}  // namespace sextant::calibration
