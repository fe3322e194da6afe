add_executable(bench_map_rules map_rules.cc)
target_link_libraries(bench_map_rules PRIVATE sextant_bench_common sextant::evaluation sextant::map_builder sextant::sfm sextant::features
                      opencv_calib3d opencv_features2d nlohmann_json::nlohmann_json)
sextant_set_warnings(bench_map_rules)

add_executable(bench_map_load map_load.cc)
target_link_libraries(bench_map_load PRIVATE sextant::map benchmark::benchmark)
sextant_set_warnings(bench_map_load)

add_executable(bench_map_scale map_scale.cc)
target_link_libraries(bench_map_scale PRIVATE sextant::localize sextant::map opencv_features2d
                      nlohmann_json::nlohmann_json CLI11::CLI11)
sextant_set_warnings(bench_map_scale)
