find_package(hwy REQUIRED)
sextant_add_test(features features_test
  SOURCES extractor_test.cc
  DEPS sextant::features sextant_testing opencv_imgproc opencv_imgcodecs)
# Its own executable: it links the operator-new counter to count allocations.
sextant_add_test(features sextant_sift_test
  SOURCES sextant_sift_test.cc
  DEPS sextant::features sextant_testing sextant_alloc_counter opencv_features2d opencv_imgproc
  NEEDS_DATA SextantSiftTest.DescriptorsHaveOpenCvBinLayout
             SextantSiftTest.RepeatableUnderASimilarityWarp
             SextantSiftTest.ThreadsGiveExactlyTheFeaturesOfOne)
# Its own executable: it links the operator-new counter to count allocations.
sextant_add_test(features keypoint_grid_test
  SOURCES keypoint_grid_test.cc
  DEPS sextant::features sextant_testing sextant_alloc_counter)
# Every SIMD target (and, with a reference from another architecture, every architecture) gives
# the same features and matches, on a desk frame of the daemon tests' scene and a kitchen frame.
sextant_add_test(features simd_targets_test
  SOURCES simd_targets_test.cc
  DEPS sextant::features sextant::localize sextant::map sextant_testing hwy::hwy
  NEEDS_DATA SimdTargets.KitchenFrame
  PROPERTIES FIXTURES_REQUIRED daemon_scene)
sextant_test_reads_scene(test_features_simd_targets_test)
