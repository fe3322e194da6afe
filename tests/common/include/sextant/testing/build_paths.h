// Where this build's sources and programs are, found from the test binary's own path so that it
// runs the same from ctest, a debugger or a shell. sextant_add_test compiles in only relative
// paths, so two clones compile tests to the same objects (ccache hits across CI runs).
#pragma once

#include <filesystem>

namespace sextant::testing {

inline std::filesystem::path BinaryDir() {
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe");
  return (exe.parent_path() / SEXTANT_TEST_BINARY_DIR_FROM_EXE).lexically_normal();
}
inline std::filesystem::path SourceDir() {
  return (BinaryDir() / SEXTANT_TEST_SOURCE_DIR_FROM_BINARY).lexically_normal();
}

}  // namespace sextant::testing
