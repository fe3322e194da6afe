sextant_add_test(map_builder builder_test
  SOURCES builder_test.cc
  DEPS sextant::map_builder sextant::sfm sextant_testing)
sextant_add_test(map_builder end_to_end_test
  SOURCES end_to_end_test.cc
  DEPS sextant::map_builder sextant::sfm sextant_testing PkgConfig::XXHASH)
