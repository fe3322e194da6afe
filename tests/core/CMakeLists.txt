sextant_add_test(core core_test
  SOURCES alignment_test.cc camera_models_test.cc camera_test.cc atomic_file_test.cc file_bytes_test.cc huge_pages_test.cc
          intrinsics_test.cc parallel_test.cc statistics_test.cc
  DEPS sextant::core sextant_testing opencv_calib3d)
