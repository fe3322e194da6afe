sextant_add_test(features features_test
  SOURCES extractor_test.cc
  DEPS sextant::features sextant_testing opencv_imgproc opencv_imgcodecs)
# Its own executable: it links the operator-new counter to count allocations.
sextant_add_test(features sextant_sift_test
  SOURCES sextant_sift_test.cc
  DEPS sextant::features sextant_testing sextant_alloc_counter opencv_features2d opencv_imgproc)
# Its own executable: it links the operator-new counter to count allocations.
sextant_add_test(features keypoint_grid_test
  SOURCES keypoint_grid_test.cc
  DEPS sextant::features sextant_testing sextant_alloc_counter)
