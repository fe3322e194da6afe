// libFuzzer target: the map file loader.
#include <cstdint>
#include <string>

#include "sextant/core/error.h"
#include "sextant/map/map_file.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    sextant::DeserializeMap(std::string(reinterpret_cast<const char*>(data), size), "map.smap");
  } catch (const sextant::InputError&) {
  }
  return 0;
}
