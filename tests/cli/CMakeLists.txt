sextant_add_test(cli cli_test
  SOURCES cli_test.cc
  DEPS sextant::map sextant_testing nlohmann_json::nlohmann_json
  NEEDS_DATA CliTest.BuildInfoAndExportOnTheQuarterFountain
             CliTest.BadInputExitsOneWithAMessageAndWritesNothing
             CliOnQuarterMap.*
             CliTest.EvalPaperRunsThePaperExperiment)
target_compile_definitions(test_cli_cli_test PRIVATE SEXTANT_CLI="$<TARGET_FILE:sextant>")
add_dependencies(test_cli_cli_test sextant)

if(TARGET sextantd)
  add_test(NAME cli/disk_full
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/disk_full.sh $<TARGET_FILE:sextant>
                   ${SEXTANT_TEST_SCENE_DIR})
  set_tests_properties(cli/disk_full PROPERTIES FIXTURES_REQUIRED daemon_scene LABELS cli)
endif()
