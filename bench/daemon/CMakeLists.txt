add_executable(bench_pipeline bench_pipeline.cc
               ${PROJECT_SOURCE_DIR}/tests/common/src/alloc_counter.cc)  # counts operator new
target_include_directories(bench_pipeline PRIVATE ${PROJECT_SOURCE_DIR}/tests/common/include)
target_link_libraries(bench_pipeline PRIVATE sextantd_lib sextant::evaluation sextant::experiment
                      sextant::capture
                      sextant::map sextant::plot sextant_bench_common opencv_calib3d
                      opencv_features2d CLI11::CLI11 fmt::fmt
                      nlohmann_json::nlohmann_json)
sextant_set_warnings(bench_pipeline)

# sextantd's latency with and without a 1 kHz rt/initialpose flood from another process
# (flood_initial_pose); bench_flood runs both (docs/daemon.md, "Network inputs").
add_executable(flood_initial_pose flood_initial_pose.cc)
target_include_directories(flood_initial_pose PRIVATE ${PROJECT_SOURCE_DIR}/lib/dds/src)
target_link_libraries(flood_initial_pose PRIVATE sextant::dds sextant_dds_types fastrtps
                      CLI11::CLI11 fmt::fmt)
sextant_set_warnings(flood_initial_pose)
add_executable(bench_flood bench_flood.cc)
target_include_directories(bench_flood PRIVATE ${PROJECT_SOURCE_DIR}/lib/dds/src)
target_link_libraries(bench_flood PRIVATE sextant::dds sextant::core sextant_dds_types fastrtps
                      CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json)
sextant_set_warnings(bench_flood)
add_dependencies(bench_flood flood_initial_pose sextantd)
