# Modules, dependencies pointing downward only (docs/architecture.md).
foreach(module core evaluation image sfm features plot map map_builder synth localize experiment capture calibration reconstruct fake_camera security dds record pipeline view)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
