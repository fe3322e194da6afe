# Benchmarks print tables (and JSON), with OpenCV's baseline in the same run. Not run by CTest.
add_subdirectory(map)
add_subdirectory(localize)
