sextant_add_library(map
  SOURCES src/keypoint_map.cc src/descriptor_forest.cc src/map_file.cc src/builder.cc src/report.cc src/export.cc
  DEPS sextant::core sextant::sfm sextant::features
  PRIVATE_DEPS sextant::plot nlohmann_json::nlohmann_json PkgConfig::XXHASH opencv_core)
