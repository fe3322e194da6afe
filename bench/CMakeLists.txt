# Benchmarks print tables (and JSON), with OpenCV's baseline in the same run. Not run by CTest.
add_subdirectory(common)
add_subdirectory(map)
add_subdirectory(localize)
add_subdirectory(daemon)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/features/CMakeLists.txt)
  add_subdirectory(features)
endif()
add_subdirectory(soak)
