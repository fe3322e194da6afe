add_executable(bench_localize_steps localize_steps.cc)
target_link_libraries(bench_localize_steps PRIVATE sextant_bench_common sextant::localize sextant::map_builder sextant::sfm
                      sextant::features opencv_calib3d opencv_features2d opencv_imgproc
                      nlohmann_json::nlohmann_json)
sextant_set_warnings(bench_localize_steps)

add_executable(bench_ransac_bounds ransac_bounds.cc)
target_link_libraries(bench_ransac_bounds PRIVATE sextant::localize opencv_calib3d CLI11::CLI11
                      fmt::fmt nlohmann_json::nlohmann_json)
sextant_set_warnings(bench_ransac_bounds)
