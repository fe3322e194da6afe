# Discovery of 50 participants on loopback, simple against Discovery Server (docs/daemon.md).
add_executable(bench_discovery discovery.cc)
# lib/dds/src for the QoS helpers; tests/common for the loopback capture (header-only).
target_include_directories(bench_discovery PRIVATE ${PROJECT_SOURCE_DIR}/lib/dds/src
                                                   ${PROJECT_SOURCE_DIR}/tests/common/include)
target_link_libraries(bench_discovery PRIVATE sextant::dds sextant_dds_types fastrtps CLI11::CLI11
                      fmt::fmt nlohmann_json::nlohmann_json)
sextant_set_warnings(bench_discovery)
