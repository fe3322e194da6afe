# docs/your-camera.md's journey, its commands run as written (tests/docs/your_camera_test.sh):
# record, calibrate, reconstruct (real COLMAP), build, sextantd, echo. About 2 minutes on 2
# cores. DDS domain 225. In the release suite only: it tests the journey (every step's parts
# have their own suites, which the sanitizer builds run), and a sanitized sextantd plus COLMAP
# would take it past its timeout.
if(TARGET sextantd AND NOT SEXTANT_SANITIZE)
  add_test(NAME docs/your_camera
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/your_camera_test.sh
                   ${PROJECT_SOURCE_DIR}/docs/your-camera.md $<TARGET_FILE:sextant>
                   $<TARGET_FILE:sextantd> ${PROJECT_SOURCE_DIR} ${SEXTANT_TEST_SCENE_DIR} 225)
  # COST: the longest test starts first, beside the others, rather than last and alone.
  set_tests_properties(docs/your_camera PROPERTIES FIXTURES_REQUIRED daemon_scene LABELS docs
                                                   TIMEOUT 900 COST 1000)
endif()
