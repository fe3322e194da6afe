# What the benches share: their command-line conventions and OpenCV's baseline loop.
add_library(sextant_bench_common INTERFACE)
target_include_directories(sextant_bench_common INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sextant_bench_common INTERFACE CLI11::CLI11 sextant::core
                      nlohmann_json::nlohmann_json fmt::fmt)
