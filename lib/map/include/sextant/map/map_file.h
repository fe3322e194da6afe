// The map file: versioned, sectioned, checksummed binary (docs/map-format.md).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

#include "sextant/map/keypoint_map.h"

namespace sextant {

inline constexpr std::uint32_t kMapFormatVersion = 1;

// Writes the map to a temporary name beside `path`, then renames it. Throws IoError; nothing
// partial is left on failure.
void WriteMap(const KeypointMap& map, const std::filesystem::path& path);
std::string SerializeMap(const KeypointMap& map);

// Reads and verifies a map file (size, checksum, every section's bounds and the arrays'
// consistency). Throws InputError saying what is wrong with which file. Nothing is allocated for
// a section before its size has been checked against the file's.
KeypointMap ReadMap(const std::filesystem::path& path);
KeypointMap DeserializeMap(std::string_view bytes, const std::string& name);

}  // namespace sextant
