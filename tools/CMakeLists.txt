add_executable(sextant
  sextant/main.cc sextant/command.cc sextant/map_commands.cc sextant/localize_commands.cc
  sextant/synth_command.cc sextant/echo_command.cc sextant/view_command.cc
  sextant/calibrate_command.cc sextant/reconstruct_command.cc sextant/record_command.cc
  sextant/dds_options.cc sextant/security_command.cc)
target_link_libraries(sextant PRIVATE sextant::experiment sextant::evaluation sextant::localize sextant::synth
                                      sextant::map_builder sextant::sfm sextant::features sextant::core
                                      sextant::dds sextant::record sextant::view sextant::map
                                      sextant::calibration sextant::reconstruct
                                      sextant::capture sextant::fake_camera sextant::security
                                      CLI11::CLI11 spdlog::spdlog nlohmann_json::nlohmann_json)
sextant_set_warnings(sextant)
install(TARGETS sextant RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(PROGRAMS colmap_triangulate DESTINATION ${CMAKE_INSTALL_BINDIR}
        RENAME sextant-colmap-triangulate)
install(PROGRAMS colmap_register_queries DESTINATION ${CMAKE_INSTALL_BINDIR}
        RENAME sextant-colmap-register-queries)
