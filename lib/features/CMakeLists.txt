find_package(hwy REQUIRED)

sextant_add_library(features
  SOURCES src/extractor.cc src/keypoint_grid.cc src/sextant_sift.cc src/sift_kernels.cc
  DEPS sextant::core sextant::image opencv_core
  PRIVATE_DEPS opencv_features2d opencv_imgproc hwy::hwy)
# sift_kernels.cc re-includes itself once per instruction set (Highway's foreach_target), by
# the path "src/sift_kernels.cc".
target_include_directories(sextant_features PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# The per-frame SIFT loops (measured by bench_sift).
set_source_files_properties(src/sextant_sift.cc src/sift_kernels.cc PROPERTIES COMPILE_OPTIONS "-O3")
