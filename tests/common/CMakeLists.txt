add_library(sextant_testing INTERFACE)
target_include_directories(sextant_testing INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sextant_testing INTERFACE GTest::gtest GTest::gmock sextant::core)

# Replaces the global operator new of the test executable that links it.
add_library(sextant_alloc_counter STATIC src/alloc_counter.cc)
target_include_directories(sextant_alloc_counter PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
sextant_set_warnings(sextant_alloc_counter)
