# sextant::dds: publishes poses and status over Fast DDS, and the subscriber behind `sextant echo`.
# The types come from idl/sextant.idl, generated at build time into the build tree (never
# committed). Fast DDS stays out of the public headers (pimpl), so users link only this target.
find_package(fastrtps REQUIRED)
find_program(FASTDDSGEN fastddsgen REQUIRED)

set(SEXTANT_IDL ${PROJECT_SOURCE_DIR}/idl/sextant.idl)
set(gen ${CMAKE_CURRENT_BINARY_DIR}/gen)
# -replace: without it fastddsgen keeps stale files and still exits 0. -cs: case-sensitive names.
add_custom_command(
  OUTPUT ${gen}/sextant.cxx ${gen}/sextant.h ${gen}/sextantPubSubTypes.cxx
         ${gen}/sextantPubSubTypes.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${gen}
  COMMAND ${FASTDDSGEN} -replace -cs -d ${gen} ${SEXTANT_IDL}
  DEPENDS ${SEXTANT_IDL}
  COMMENT "fastddsgen idl/sextant.idl"
  VERBATIM)
add_library(sextant_dds_types STATIC ${gen}/sextant.cxx ${gen}/sextantPubSubTypes.cxx)
set_target_properties(sextant_dds_types PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(sextant_dds_types SYSTEM PUBLIC ${gen})
target_link_libraries(sextant_dds_types PUBLIC fastrtps fastcdr)

sextant_add_library(dds
  SOURCES src/samples.cc src/topics.cc src/qos.cc src/discovery.cc src/participant.cc src/convert.cc
          src/publisher.cc src/subscriber.cc src/transform_history.cc src/input_checks.cc
  DEPS sextant::core sextant::security Eigen3::Eigen
  PRIVATE_DEPS sextant_dds_types fastrtps fastcdr spdlog::spdlog fmt::fmt)
