sextant_add_test(reconstruct reconstruct_test
  SOURCES reconstruct_test.cc
  DEPS sextant::reconstruct sextant::sfm opencv_imgcodecs opencv_imgproc fmt::fmt)
