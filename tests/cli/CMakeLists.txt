sextant_add_test(cli cli_test
  SOURCES cli_test.cc
  DEPS sextant::map sextant_testing nlohmann_json::nlohmann_json)
target_compile_definitions(test_cli_cli_test PRIVATE SEXTANT_CLI="$<TARGET_FILE:sextant>")
add_dependencies(test_cli_cli_test sextant)
