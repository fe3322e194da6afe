sextant_add_test(evaluation evaluation_test
  SOURCES pose_list_test.cc tum_test.cc run_evaluation_test.cc evaluate_run_test.cc
          rotation_scale_test.cc
  DEPS sextant::evaluation sextant::sfm sextant_testing
  NEEDS_DATA PosedCamerasTest.SharedListAgreesWithTheColmapModel)
