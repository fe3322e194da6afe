# The MCAP writer's bytes (C++), and real `sextant echo --mcap` recordings read back by
# independent readers (@mcap/core, @foxglove/rosmsg2-serialization) in Node.js.
find_package(ZLIB REQUIRED)

sextant_add_test(record mcap_writer_test
  SOURCES mcap_writer_test.cc ros2_recorder_test.cc
  DEPS sextant::record sextant_testing ZLIB::ZLIB)

# Frames from the fake camera into a folder, read back by the replay.
sextant_add_test(record frame_recorder_test
  SOURCES frame_recorder_test.cc
  DEPS sextant::record sextant::capture sextant::fake_camera sextant_testing opencv_core)

# Writes <build>/tests/record/recordings/ for record/mcap_read (DDS domain 119).
sextant_add_test(record echo_mcap_test SERIAL
  SOURCES echo_mcap_test.cc
  DEPS sextant_dds_test_util sextant::record nlohmann_json::nlohmann_json
  PROPERTIES FIXTURES_SETUP record_mcap)
target_include_directories(test_record_echo_mcap_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/dds)
add_dependencies(test_record_echo_mcap_test sextant)

sextant_add_node_test(record mcap_read SCRIPT read_mcap.mjs
  ARGS ${CMAKE_CURRENT_BINARY_DIR}/recordings)
# Beside the npm fixture that sextant_add_node_test requires.
set_property(TEST record/mcap_read APPEND PROPERTY FIXTURES_REQUIRED record_mcap)
