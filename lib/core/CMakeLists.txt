configure_file(include/sextant/core/version.h.in
               ${CMAKE_CURRENT_BINARY_DIR}/include/sextant/core/version.h @ONLY)
sextant_add_library(core
  SOURCES src/alignment.cc src/atomic_file.cc src/camera.cc src/child_process.cc src/error.cc
          src/file_bytes.cc src/huge_pages.cc src/intrinsics.cc src/parallel.cc src/progress.cc
          src/statistics.cc
  DEPS Eigen3::Eigen fmt::fmt Threads::Threads)
target_include_directories(sextant_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>)

# Helpers the modules share but do not offer (the text parsers' line and field reading): linked
# privately, so that no public header can reach them.
add_library(sextant_core_internal INTERFACE)
add_library(sextant::core_internal ALIAS sextant_core_internal)
target_include_directories(sextant_core_internal INTERFACE
                           $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/internal>)
target_link_libraries(sextant_core_internal INTERFACE sextant_core)
