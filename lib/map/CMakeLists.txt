# The runtime map: what the tracker loads (keypoints, descriptors, KD-trees, the file).
sextant_add_library(map
  SOURCES src/keypoint_map.cc src/descriptor_forest.cc src/map_file.cc
  DEPS sextant::core sextant::features
  PRIVATE_DEPS PkgConfig::XXHASH)
