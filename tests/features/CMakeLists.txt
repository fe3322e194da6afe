sextant_add_test(features features_test
  SOURCES extractor_test.cc
  DEPS sextant::features sextant_testing opencv_imgproc opencv_imgcodecs)
