sextant_add_test(calibration calibration_test
  SOURCES calibration_test.cc
  DEPS sextant::calibration sextant::synth sextant_testing nlohmann_json::nlohmann_json
       opencv_imgcodecs)
# `sextant synth --board` then `sextant calibrate`, as a user runs them.
sextant_add_test(calibration cli_test
  SOURCES cli_test.cc
  DEPS sextant::synth sextant_testing nlohmann_json::nlohmann_json)
target_compile_definitions(test_calibration_cli_test PRIVATE SEXTANT_CLI="$<TARGET_FILE:sextant>")
add_dependencies(test_calibration_cli_test sextant)
