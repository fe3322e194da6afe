sextant_add_test(map_builder builder_test
  SOURCES builder_test.cc map_build_test.cc point_refinement_test.cc
  DEPS sextant::map_builder sextant::sfm sextant_testing)
# MatchPointsToView is internal to the module (lib/map_builder/src).
target_include_directories(test_map_builder_builder_test PRIVATE ${PROJECT_SOURCE_DIR}/lib/map_builder/src)
sextant_add_test(map_builder end_to_end_test
  SOURCES end_to_end_test.cc
  DEPS sextant::map_builder sextant::sfm sextant_testing PkgConfig::XXHASH
  NEEDS_DATA FountainQuarter.*)
