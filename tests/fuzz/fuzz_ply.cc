// libFuzzer target: PLY point clouds (ASCII and binary little-endian).
#include <cstdint>
#include <sstream>
#include <string>

#include "sextant/core/error.h"
#include "sextant/sfm/ply.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  try {
    sextant::ReadPly(in, "cloud.ply");
  } catch (const sextant::InputError&) {
  }
  return 0;
}
