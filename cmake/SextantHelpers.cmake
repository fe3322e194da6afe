# Helpers that give every module the same shape: one library target per folder under lib/,
# aliased sextant::<module>, public headers under include/sextant/<module>/.

function(sextant_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
                                           -Wconversion -Wno-sign-conversion)
  if(SEXTANT_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# sextant_add_library(NAME SOURCES ... DEPS ...)
function(sextant_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(sextant_${name} ${ARG_SOURCES})
  add_library(sextant::${name} ALIAS sextant_${name})
  target_include_directories(sextant_${name} PUBLIC
                             $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                             $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(sextant_${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  sextant_set_warnings(sextant_${name})
endfunction()

# sextant_add_test(MODULE NAME SOURCES ... DEPS ...): one executable per module suite,
# registered with CTest as <module>/<name>.
function(sextant_add_test module name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;LABELS" ${ARGN})
  set(target test_${module}_${name})
  add_executable(${target} ${ARG_SOURCES})
  target_link_libraries(${target} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gmock GTest::gtest_main)
  sextant_set_warnings(${target})
  add_test(NAME ${module}/${name} COMMAND ${target})
  set_tests_properties(${module}/${name} PROPERTIES
                       ENVIRONMENT "SEXTANT_SOURCE_DIR=${PROJECT_SOURCE_DIR};SEXTANT_BINARY_DIR=${PROJECT_BINARY_DIR}"
                       LABELS "${module};${ARG_LABELS}")
endfunction()
