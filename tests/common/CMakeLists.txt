add_library(sextant_testing INTERFACE)
target_include_directories(sextant_testing INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sextant_testing INTERFACE GTest::gtest)
