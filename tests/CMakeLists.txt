# One GoogleTest executable per module suite, CTest names <module>/<test>.
add_subdirectory(common)
# The independent JS clients (tests/js/package-lock.json) that the Node.js tests run against
# Sextant, installed into the build tree once per lock.
add_test(NAME js/npm_ci COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/js/npm_setup.sh ${PROJECT_SOURCE_DIR}
                                ${PROJECT_BINARY_DIR})
set_tests_properties(js/npm_ci PROPERTIES LABELS js FIXTURES_SETUP sextant_js)
# The built-in scene with a short video and its map, made once per build folder by the fixture
# daemon/scene (tests/daemon) for the daemon and SIMD tests. Sanitizer builds take it from the
# release build (scripts/test), and a cross build from the native one (scripts/cross-test), so
# that they need not render it.
set(SEXTANT_TEST_SCENE_DIR ${PROJECT_BINARY_DIR}/test-scenes/daemon CACHE PATH
    "where the daemon tests' scene is made")
set(SEXTANT_SCENE_TOOL "" CACHE FILEPATH "the sextant binary that makes it (default: this build's)")
# sextant_test_reads_scene(TARGET): the test finds the scene at SEXTANT_TEST_SCENE_FROM_BINARY
# (relative to the build folder, the same in every clone) and runs after the fixture makes it.
function(sextant_test_reads_scene target)
  file(RELATIVE_PATH scene_from_binary ${PROJECT_BINARY_DIR} ${SEXTANT_TEST_SCENE_DIR})
  target_compile_definitions(${target} PRIVATE
                             SEXTANT_TEST_SCENE_FROM_BINARY="${scene_from_binary}")
endfunction()
foreach(module core evaluation image sfm features plot map map_builder synth localize capture calibration fake_camera security dds pipeline experiment daemon reconstruct cli record view docs)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()

add_subdirectory(fuzz)

add_test(NAME style/clang-format COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/format_check.sh ${PROJECT_SOURCE_DIR})
# Every header and shared library of the build comes from a listed Debian package (issue 13).
add_test(NAME install/check-deps
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install/check_deps_test.sh ${PROJECT_SOURCE_DIR}
                 ${PROJECT_BINARY_DIR})
set_tests_properties(install/check-deps PROPERTIES LABELS install)
# The Debian package of this build (scripts/package), for the builds that ship.
if(NOT SEXTANT_INSTRUMENTED)
  add_test(NAME install/package
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install/package_test.sh ${PROJECT_SOURCE_DIR}
                   ${PROJECT_BINARY_DIR})
  # It rebuilds the tree when the commit changed (the version): nothing reads programs meanwhile.
  set_tests_properties(install/package PROPERTIES LABELS install RESOURCE_LOCK build_tree)
endif()
