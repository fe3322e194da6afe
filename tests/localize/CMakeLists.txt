sextant_add_test(localize localize_test
  SOURCES p3p_test.cc absolute_pose_test.cc
  DEPS sextant::localize sextant_testing)
