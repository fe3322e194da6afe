// libFuzzer target: sextantd's YAML configuration (yaml-cpp and Sextant's field checks).
#include <cstdint>
#include <string>

#include "config.h"
#include "sextant/core/error.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    sextant::daemon::ParseConfig(std::string(reinterpret_cast<const char*>(data), size),
                                 "/fuzz/sextant.yaml");
  } catch (const sextant::InputError&) {
  }
  return 0;
}
