sextant_add_test(image image_test
  SOURCES image_test.cc
  DEPS sextant::image sextant_testing opencv_imgcodecs opencv_imgproc)
