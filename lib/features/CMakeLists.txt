sextant_add_library(features
  SOURCES src/extractor.cc
  DEPS sextant::core opencv_core
  PRIVATE_DEPS opencv_features2d opencv_imgcodecs opencv_imgproc)
