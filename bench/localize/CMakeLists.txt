add_executable(bench_localize_steps localize_steps.cc)
target_link_libraries(bench_localize_steps PRIVATE sextant_bench_common sextant::localize sextant::evaluation sextant::map_builder sextant::sfm
                      sextant::features opencv_calib3d opencv_features2d opencv_imgproc
                      nlohmann_json::nlohmann_json)
sextant_set_warnings(bench_localize_steps)

add_executable(bench_ransac_bounds ransac_bounds.cc)
target_link_libraries(bench_ransac_bounds PRIVATE sextant::localize opencv_calib3d CLI11::CLI11
                      fmt::fmt nlohmann_json::nlohmann_json)
sextant_set_warnings(bench_ransac_bounds)

# One thread tracking a video, Sextant's or OpenCV's: bench/localize/count_instructions counts
# what a frame costs on another architecture by running it under qemu.
add_executable(bench_frame_cost frame_cost.cc)
target_link_libraries(bench_frame_cost PRIVATE sextant::localize sextant::map sextant::image
                      sextant_bench_common opencv_calib3d opencv_features2d CLI11::CLI11 fmt::fmt)
sextant_set_warnings(bench_frame_cost)
