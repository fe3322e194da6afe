// The /dev/shm files of one process, so that a test asserts on its own files only: other DDS
// programs on the machine (a ROS 2 node) may have theirs there.
#pragma once

#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <system_error>
#include <vector>

namespace sextant::testing {

// The /dev/shm files process `pid` has mapped or open (Fast DDS's shared-memory transport and
// data sharing keep theirs mapped while the participant lives, and their locks open).
inline std::vector<std::string> DevShmFilesOfProcess(int pid) {
  std::set<std::string> files;
  const std::string proc = "/proc/" + std::to_string(pid);
  std::ifstream maps(proc + "/maps");
  std::string line;
  while (std::getline(maps, line)) {
    const std::size_t at = line.find("/dev/shm/");
    if (at != std::string::npos) files.insert(line.substr(at));
  }
  std::error_code error;
  for (const auto& entry : std::filesystem::directory_iterator(proc + "/fd", error)) {
    const std::string target = std::filesystem::read_symlink(entry.path(), error).string();
    if (!error && target.starts_with("/dev/shm/")) files.insert(target);
  }
  return {files.begin(), files.end()};
}

}  // namespace sextant::testing
