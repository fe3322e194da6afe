add_executable(bench_soak soak.cc)
target_link_libraries(bench_soak PRIVATE sextant::dds sextant::plot CLI11::CLI11 fmt::fmt
                      nlohmann_json::nlohmann_json)
target_compile_definitions(bench_soak PRIVATE SEXTANT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(bench_soak sextantd)
sextant_set_warnings(bench_soak)

add_executable(bench_startup startup.cc)
target_link_libraries(bench_startup PRIVATE sextant::dds sextant::map opencv_features2d
                      CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json)
target_compile_definitions(bench_startup PRIVATE SEXTANT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(bench_startup sextantd)
sextant_set_warnings(bench_startup)
