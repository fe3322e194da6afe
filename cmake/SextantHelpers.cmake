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

# sextant_add_test(MODULE NAME SOURCES ... DEPS ... [SERIAL] [PROPERTIES ...]): one
# executable per module suite, each of its test cases its own CTest test named
# <module>/<name>/<Suite.Case> (listed when ctest runs), labelled with the module. SERIAL: the
# cases never run at the same time as each other (they share DDS domains or processes); other
# suites still run beside them. PROPERTIES: more CTest properties for every case.
# NEEDS_DATA filter...: the cases that read the shared scenes (SEXTANT_DATA), as GoogleTest
# filter patterns ("*" for all, "Suite.*", "Suite.Case"); they also carry the label needs-data,
# which scripts/test leaves out, and names, when the data is not there.
function(sextant_add_test module name)
  cmake_parse_arguments(ARG "SERIAL" "" "SOURCES;DEPS;PROPERTIES;NEEDS_DATA" ${ARGN})
  set(target test_${module}_${name})
  add_executable(${target} ${ARG_SOURCES})
  target_link_libraries(${target} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gmock GTest::gtest_main)
  sextant_set_warnings(${target})
  # sextant/testing/build_paths.h: relative paths only, the same in every clone.
  file(RELATIVE_PATH binary_from_exe ${CMAKE_CURRENT_BINARY_DIR} ${PROJECT_BINARY_DIR})
  file(RELATIVE_PATH source_from_binary ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${target} PRIVATE
                             SEXTANT_TEST_BINARY_DIR_FROM_EXE="${binary_from_exe}"
                             SEXTANT_TEST_SOURCE_DIR_FROM_BINARY="${source_from_binary}")
  set(lock "")
  if(ARG_SERIAL)
    set(lock RESOURCE_LOCK ${target})
  endif()
  # The list is read when ctest runs (PRE_TEST), so that building runs no test binary; sanitizer
  # builds start slowly, hence the long discovery timeout. With NEEDS_DATA, one discovery for
  # the cases that read the data and one for the others.
  set(filters "")
  if(ARG_NEEDS_DATA)
    list(JOIN ARG_NEEDS_DATA ":" data_cases)
    set(filters "${data_cases}")
    if(NOT data_cases STREQUAL "*")
      list(APPEND filters "-${data_cases}")
    endif()
  endif()
  if(NOT filters)
    set(filters "*")
    set(data_cases "")
  endif()
  foreach(filter ${filters})
    set(list_name ${target}_TESTS)
    if(filter STREQUAL data_cases)
      set(list_name ${target}_DATA_TESTS)
    endif()
    gtest_discover_tests(${target}
      TEST_PREFIX "${module}/${name}/"
      TEST_FILTER "${filter}"
      TEST_LIST ${list_name}
      DISCOVERY_MODE PRE_TEST
      DISCOVERY_TIMEOUT 60
      NO_PRETTY_VALUES
      PROPERTIES
        LABELS "${module}"
        ${lock}
        ${ARG_PROPERTIES})
  endforeach()
  if(data_cases)
    # The second label goes on after discovery, by name: gtest_discover_tests (CMake 3.25)
    # splits a list-valued property.
    set(label_file ${CMAKE_CURRENT_BINARY_DIR}/${target}_needs_data.cmake)
    file(WRITE ${label_file}
         "foreach(test IN LISTS ${target}_DATA_TESTS)\n"
         "  set_tests_properties(\"\${test}\" PROPERTIES LABELS \"${module};needs-data\")\n"
         "endforeach()\n")
    set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${label_file})
  endif()
endfunction()

# sextant_add_node_test(MODULE NAME SCRIPT file.mjs [FILES ...] [ARGS ...] [SERIAL]
# [PROPERTIES ...]): a test run by Node.js with the independent JS clients of tests/js (npm ci
# into <build>/js by the js/npm_ci fixture). The script and FILES are copied beside
# node_modules, where ES modules find their packages. Named <module>/<NAME>.
function(sextant_add_node_test module name)
  cmake_parse_arguments(ARG "SERIAL" "SCRIPT" "FILES;ARGS;PROPERTIES" ${ARGN})
  find_program(SEXTANT_NODE node REQUIRED)
  set(js_dir ${PROJECT_BINARY_DIR}/js)
  foreach(file ${ARG_SCRIPT} ${ARG_FILES})
    get_filename_component(file_name ${file} NAME)
    configure_file(${file} ${js_dir}/${module}/${file_name} COPYONLY)
  endforeach()
  get_filename_component(script_name ${ARG_SCRIPT} NAME)
  add_test(NAME ${module}/${name} COMMAND ${SEXTANT_NODE} ${js_dir}/${module}/${script_name}
                                          ${ARG_ARGS})
  set(lock "")
  if(ARG_SERIAL)
    set(lock RESOURCE_LOCK ${module}_node)
  endif()
  set_tests_properties(${module}/${name} PROPERTIES LABELS "${module}" FIXTURES_REQUIRED
                       sextant_js ${lock} ${ARG_PROPERTIES})
endfunction()
