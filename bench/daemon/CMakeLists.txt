add_executable(bench_pipeline bench_pipeline.cc
               ${PROJECT_SOURCE_DIR}/tests/common/src/alloc_counter.cc)  # counts operator new
target_include_directories(bench_pipeline PRIVATE ${PROJECT_SOURCE_DIR}/tests/common/include)
target_link_libraries(bench_pipeline PRIVATE sextantd_lib sextant::evaluation sextant::capture
                      sextant::map sextant::plot sextant_bench_common opencv_calib3d
                      opencv_features2d CLI11::CLI11 fmt::fmt
                      nlohmann_json::nlohmann_json)
sextant_set_warnings(bench_pipeline)
