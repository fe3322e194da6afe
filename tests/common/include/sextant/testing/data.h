// Test helpers: the shared data folder (SEXTANT_DATA) and scratch folders.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace sextant::testing {

// The folder named by SEXTANT_DATA, or empty when it is unset or missing; says nothing. For a
// suite's SetUpTestSuite, whose failure GoogleTest reports as skipped cases: the cases
// themselves then call DataDir.
inline std::filesystem::path FindDataDir() {
  const char* env = std::getenv("SEXTANT_DATA");
  if (env == nullptr || !std::filesystem::is_directory(env)) return {};
  return env;
}

// The folder named by SEXTANT_DATA. A test that needs it fails (never skips) when it is unset
// or missing, with a message that says how to provide it. Such a test is listed in its
// CMakeLists.txt with NEEDS_DATA (the label needs-data).
inline std::filesystem::path DataDir() {
  std::filesystem::path data = FindDataDir();
  if (data.empty()) {
    const char* env = std::getenv("SEXTANT_DATA");
    ADD_FAILURE() << "this test needs the shared data: set SEXTANT_DATA to the folder holding "
                     "strecha_fountain_P11_quarter/ (CI uses ../shared/data); got "
                  << (env ? env : "(unset)");
  }
  return data;
}

// A fresh empty folder under the system temp dir, removed when the object dies.
class ScratchDir {
 public:
  ScratchDir() {
    std::random_device entropy;
    path_ = std::filesystem::temp_directory_path() /
            ("sextant-test-" + std::to_string(entropy()) + std::to_string(entropy()));
    std::filesystem::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

// Writes `bytes` to `path` (a test's damaged or hand-made file).
inline void WriteBytes(const std::filesystem::path& path, const std::vector<std::uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
}

// Writes `text` to `path` (a test's hand-made text file).
inline void WriteText(const std::filesystem::path& path, const std::string& text) {
  std::ofstream(path) << text;
}

// A whole file, its bytes as they are; empty when it cannot be read.
inline std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace sextant::testing
