find_library(VLFEAT_LIBRARY vl REQUIRED)
find_path(VLFEAT_INCLUDE_DIR vl/sift.h REQUIRED)

add_executable(bench_sift sift.cc)
target_include_directories(bench_sift SYSTEM PRIVATE ${VLFEAT_INCLUDE_DIR})
target_link_libraries(bench_sift PRIVATE sextant_bench_common sextant::features ${VLFEAT_LIBRARY} opencv_features2d
                      opencv_imgproc nlohmann_json::nlohmann_json fmt::fmt)
sextant_set_warnings(bench_sift)

add_executable(bench_sift_localize sift_localize.cc)
target_link_libraries(bench_sift_localize PRIVATE sextant_bench_common sextant::localize sextant::evaluation sextant::map_builder sextant::sfm
                      sextant::features nlohmann_json::nlohmann_json fmt::fmt)
sextant_set_warnings(bench_sift_localize)
