#include "sextant/reconstruct/stages.h"

#include <fmt/format.h>

#include <fstream>
#include <sstream>

#include "sextant/core/atomic_file.h"
#include "sextant/core/error.h"

namespace sextant::reconstruct {

namespace fs = std::filesystem;

namespace {
constexpr const char* kSecondsPrefix = "# seconds ";
}

fs::path StageMarkers::MarkerPath(const std::string& stage) const {
  return dir_ / (stage + ".done");
}

std::optional<double> StageMarkers::Done(const std::string& stage,
                                         const std::string& arguments) const {
  std::ifstream in(MarkerPath(stage));
  if (!in) return std::nullopt;
  std::string recorded, line;
  double seconds = 0;
  while (std::getline(in, line)) {
    if (line.starts_with(kSecondsPrefix)) {
      seconds = std::stod(line.substr(std::string(kSecondsPrefix).size()));
    } else {
      recorded += line + "\n";
    }
  }
  if (recorded != arguments + "\n") return std::nullopt;
  return seconds;
}

void StageMarkers::MarkDone(const std::string& stage, const std::string& arguments,
                            double seconds) const {
  std::error_code error;
  fs::create_directories(dir_, error);
  if (error) throw IoError("cannot create " + dir_.string() + ": " + error.message());
  WriteFileAtomically(MarkerPath(stage), [&](std::ostream& out) {
    out << arguments << '\n' << kSecondsPrefix << fmt::format("{:.3f}", seconds) << '\n';
  });
}

void StageMarkers::Clear(const std::string& stage) const {
  std::error_code error;
  fs::remove(MarkerPath(stage), error);
}

}  // namespace sextant::reconstruct
