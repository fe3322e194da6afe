sextant_add_test(reconstruct reconstruct_test
  SOURCES reconstruct_test.cc
  DEPS sextant::reconstruct sextant::sfm sextant_testing opencv_imgcodecs opencv_imgproc
       opencv_videoio fmt::fmt)
# After tests/daemon, which sets SEXTANT_TEST_SCENE_DIR. Real COLMAP on the daemon tests' desk video (made by the daemon/scene fixture): about a
# minute on 2 cores.
sextant_add_test(reconstruct cli_test
  SOURCES cli_test.cc
  DEPS sextant::sfm sextant_testing nlohmann_json::nlohmann_json
  PROPERTIES FIXTURES_REQUIRED daemon_scene TIMEOUT 600)
file(RELATIVE_PATH scene_from_binary ${PROJECT_BINARY_DIR} ${SEXTANT_TEST_SCENE_DIR})
target_compile_definitions(test_reconstruct_cli_test PRIVATE
                           SEXTANT_TEST_SCENE_FROM_BINARY="${scene_from_binary}")
add_dependencies(test_reconstruct_cli_test sextant)
