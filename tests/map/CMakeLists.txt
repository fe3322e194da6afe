sextant_add_test(map map_test
  SOURCES builder_test.cc descriptor_forest_test.cc map_file_test.cc
  DEPS sextant::map sextant::sfm sextant_testing PkgConfig::XXHASH)
sextant_add_test(map end_to_end_test
  SOURCES end_to_end_test.cc
  DEPS sextant::map sextant::sfm sextant_testing PkgConfig::XXHASH)
