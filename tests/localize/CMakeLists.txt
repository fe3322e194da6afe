sextant_add_test(localize localize_test
  SOURCES p3p_test.cc absolute_pose_test.cc matcher_test.cc world_pose_test.cc
          frame_camera_test.cc gp3p_test.cc generalized_pose_test.cc
  DEPS sextant::localize sextant_alloc_counter sextant_testing)
sextant_add_test(localize localizer_test
  SOURCES localizer_test.cc
  DEPS sextant::localize sextant::evaluation sextant::map_builder sextant::sfm sextant_testing
  NEEDS_DATA LocalizerOnQuarter.*)
