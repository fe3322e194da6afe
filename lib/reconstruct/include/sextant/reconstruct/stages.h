// Resumable work: a stage that finished leaves WORK/stages/<stage>.done holding its arguments,
// and is skipped next time when they are the same.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

namespace sextant::reconstruct {

class StageMarkers {
 public:
  explicit StageMarkers(std::filesystem::path work) : dir_(std::move(work) / "stages") {}

  // The seconds the stage took when it is done with these arguments, else nullopt.
  std::optional<double> Done(const std::string& stage, const std::string& arguments) const;
  void MarkDone(const std::string& stage, const std::string& arguments, double seconds) const;
  void Clear(const std::string& stage) const;
  std::filesystem::path MarkerPath(const std::string& stage) const;

 private:
  std::filesystem::path dir_;
};

}  // namespace sextant::reconstruct
