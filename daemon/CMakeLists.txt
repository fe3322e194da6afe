# sextantd: configuration and wiring in a library (the tests link it), a thin main.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
find_package(yaml-cpp REQUIRED)

add_library(sextantd_lib STATIC config.cc daemon.cc dds_sink.cc map_loader.cc map_swapper.cc notifier.cc
                               rig_tracker.cc source.cc stall_hook.cc status_report.cc stop_guard.cc)
target_include_directories(sextantd_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sextantd_lib PUBLIC sextant::pipeline sextant::capture sextant::localize
                                          sextant::map sextant::dds sextant::image yaml-cpp
                                   PRIVATE sextant::fake_camera PkgConfig::SYSTEMD
                                           PkgConfig::XXHASH spdlog::spdlog)
sextant_set_warnings(sextantd_lib)

add_executable(sextantd main.cc)
target_link_libraries(sextantd PRIVATE sextantd_lib CLI11::CLI11 spdlog::spdlog)
sextant_set_warnings(sextantd)
install(TARGETS sextantd RUNTIME DESTINATION ${CMAKE_INSTALL_SBINDIR})
