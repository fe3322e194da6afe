# `sextant view`: the Foxglove WebSocket protocol's encoding (unit tests), the server's
# options, port and files (a raw socket client), then real clients nobody here wrote (Node.js,
# tests/js): Foxglove's own FoxgloveClient and headless Chromium on the page, while sextantd
# replays the daemon tests' desk scene. Each Node test has its own DDS domain (210..219).
sextant_add_test(view protocol SOURCES protocol_test.cc DEPS sextant::view nlohmann_json::nlohmann_json)
sextant_add_test(view server SOURCES server_test.cc DEPS sextant::view sextant_testing)

# The daemon only feeds the view here. A sanitizer build's own sextantd locates a frame in
# seconds (its locate stage "stalls" every few frames), too slow to feed a page, so those builds
# take the release build's, beside the scene tool; the sanitized daemon has its own suites.
set(view_daemon $<TARGET_FILE:sextantd>)
if((SEXTANT_SANITIZE OR SEXTANT_TSAN) AND SEXTANT_SCENE_TOOL)
  get_filename_component(release_tools ${SEXTANT_SCENE_TOOL} DIRECTORY)
  get_filename_component(view_daemon ${release_tools}/../daemon/sextantd ABSOLUTE)
endif()
set(view_node_args $<TARGET_FILE:sextant> ${view_daemon} ${SEXTANT_TEST_SCENE_DIR}
                   ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR})
sextant_add_node_test(view foxglove_client SCRIPT foxglove_client_test.mjs FILES harness.mjs
  ARGS ${view_node_args} 210
  PROPERTIES TIMEOUT 400)
sextant_add_node_test(view page SCRIPT page_test.mjs FILES harness.mjs
  ARGS ${view_node_args} 212
  PROPERTIES TIMEOUT 400 RESOURCE_LOCK chromium)
sextant_add_node_test(view cli SCRIPT cli_test.mjs FILES harness.mjs
  ARGS ${view_node_args} 214
  PROPERTIES TIMEOUT 60)
# They also need the desk scene (daemon/scene); a list cannot pass through PROPERTIES.
set_tests_properties(view/foxglove_client view/page PROPERTIES FIXTURES_REQUIRED
                     "sextant_js;daemon_scene")
