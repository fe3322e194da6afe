sextant_add_test(map map_test
  SOURCES descriptor_forest_test.cc map_file_test.cc
  DEPS sextant::map sextant_testing PkgConfig::XXHASH)
