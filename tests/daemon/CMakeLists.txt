sextant_add_test(daemon config SOURCES config_test.cc DEPS sextantd_lib sextant_testing)
# Which source a config opens; a "fake:" device is the fake camera (no hardware needed).
sextant_add_test(daemon source SOURCES source_test.cc DEPS sextantd_lib sextant_testing)
# The readiness, reload and watchdog messages (a fake notifier), the status and diagnostics.
sextant_add_test(daemon service SOURCES service_test.cc DEPS sextantd_lib)
# The rig's thread in process: a simulated rig's frame sets, nothing allocated per set.
sextant_add_test(daemon rig_tracker SOURCES rig_tracker_test.cc DEPS sextantd_lib sextant_alloc_counter)

# The built-in scene with a short video and its map (SEXTANT_TEST_SCENE_DIR, tests/CMakeLists.txt),
# made once per build folder.
set(scene_dir ${SEXTANT_TEST_SCENE_DIR})
set(scene_tool ${SEXTANT_SCENE_TOOL})
if(NOT scene_tool)
  set(scene_tool $<TARGET_FILE:sextant>)
endif()
add_test(NAME daemon/scene COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/make_scene.sh ${scene_tool} ${scene_dir})
set_tests_properties(daemon/scene PROPERTIES FIXTURES_SETUP daemon_scene TIMEOUT 600)

# The desk through three lenses (pinhole, a 190-degree fisheye, a strong wide lens), beside the
# daemon's scene (so that sanitizer and cross builds reuse the release build's).
get_filename_component(lenses_dir ${scene_dir}/../lenses ABSOLUTE)
add_test(NAME daemon/lens_scenes
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/make_lens_scenes.sh ${scene_tool} ${lenses_dir})
set_tests_properties(daemon/lens_scenes PROPERTIES FIXTURES_SETUP lens_scenes TIMEOUT 900
                     LABELS daemon)

# A hand-held video of fast turns (up to about 275 deg/s) with motion blur, and its map, beside
# the daemon's scene.
get_filename_component(fast_turns_dir ${scene_dir}/../fast_turns ABSOLUTE)
add_test(NAME daemon/fast_turn_scene
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/make_scene.sh ${scene_tool} ${fast_turns_dir}
                 --train-views 16 --query-views 0 --video-seconds 8 --supersample 2 --motion-blur)
set_tests_properties(daemon/fast_turn_scene PROPERTIES FIXTURES_SETUP fast_turn_scene
                     TIMEOUT 900 LABELS daemon)

# daemon_process_test(NAME SOURCE TIMEOUT DEPENDS... [NEEDS_DATA filter...] [FIXTURES name...]):
# tests that run the real sextantd on the scene made by daemon/scene (and the FIXTURES'), one
# case at a time (TIMEOUT seconds each).
function(daemon_process_test name source timeout)
  cmake_parse_arguments(ARG "" "" "NEEDS_DATA;FIXTURES" ${ARGN})
  sextant_add_test(daemon ${name} SOURCES ${source}
    DEPS sextant::dds sextant::localize sextant::evaluation sextant_testing opencv_imgcodecs
    SERIAL
    NEEDS_DATA ${ARG_NEEDS_DATA}
    PROPERTIES FIXTURES_REQUIRED daemon_scene TIMEOUT ${timeout})
  if(ARG_FIXTURES)
    # After discovery, by name: gtest_discover_tests (CMake 3.25) splits a list-valued property.
    set(fixtures_file ${CMAKE_CURRENT_BINARY_DIR}/test_daemon_${name}_fixtures.cmake)
    list(JOIN ARG_FIXTURES ";" fixtures)
    file(WRITE ${fixtures_file}
         "foreach(test IN LISTS test_daemon_${name}_TESTS)\n"
         "  set_tests_properties(\"\${test}\" PROPERTIES FIXTURES_REQUIRED \"daemon_scene;${fixtures}\")\n"
         "endforeach()\n")
    set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${fixtures_file})
  endif()
  sextant_test_reads_scene(test_daemon_${name})
  add_dependencies(test_daemon_${name} sextantd ${ARG_UNPARSED_ARGUMENTS})
endfunction()

daemon_process_test(end_to_end daemon_test.cc 300 cyclone_ros_peer sextant)
target_compile_definitions(test_daemon_end_to_end PRIVATE
                           CYCLONE_ROS_PEER="$<TARGET_FILE:cyclone_ros_peer>")

add_test(NAME daemon/systemd_unit
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_unit.sh ${PROJECT_BINARY_DIR}/systemd/sextant.service
                 $<TARGET_FILE:sextantd> 1.4)
set_tests_properties(daemon/systemd_unit PROPERTIES LABELS daemon)
# Secured with the shipped drop-in (LoadCredential=, --enclave %d): no more exposed.
add_test(NAME daemon/systemd_unit_secured
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_unit.sh ${PROJECT_BINARY_DIR}/systemd/sextant.service
                 $<TARGET_FILE:sextantd> 1.4 ${PROJECT_BINARY_DIR}/systemd/sextant-security.conf)
set_tests_properties(daemon/systemd_unit_secured PROPERTIES LABELS daemon)

# The lean real-time core: sextantd's library closure (issue 17).
add_test(NAME daemon/library_closure
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_closure.sh $<TARGET_FILE:sextantd>
                 $<TARGET_FILE:sextant_opencv_codecs> 80)
set_tests_properties(daemon/library_closure PROPERTIES LABELS daemon RESOURCE_LOCK build_tree)

daemon_process_test(faults faults_test.cc 300)
# Discovery Server mode: Debian's fast-discovery-server, sextantd and `sextant echo` as its
# clients with multicast off (domains 218..221).
daemon_process_test(discovery_server discovery_server_test.cc 120 sextant)
# The Discovery Server's example unit: verified, and exposed no more than sextant.service.
add_test(NAME daemon/discovery_server_unit
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_unit.sh
                 ${PROJECT_SOURCE_DIR}/systemd/sextant-discovery-server.service
                 /usr/bin/fast-discovery-server 1.4)
set_tests_properties(daemon/discovery_server_unit PROPERTIES LABELS daemon)

# Every lens end to end: locate and sextantd on the lens scenes, against the pinhole's figures.
daemon_process_test(lenses lenses_test.cc 600 sextant FIXTURES lens_scenes)
target_link_libraries(test_daemon_lenses PRIVATE sextant::sfm)
file(RELATIVE_PATH lenses_from_binary ${PROJECT_BINARY_DIR} ${lenses_dir})
target_compile_definitions(test_daemon_lenses PRIVATE
                           SEXTANT_TEST_LENSES_FROM_BINARY="${lenses_from_binary}")

# Fast turns with motion blur, paced, with the shipped config: 99 % tracked, no gap over 0.5 s.
daemon_process_test(fast_turns fast_turns_test.cc 300 FIXTURES fast_turn_scene)
target_link_libraries(test_daemon_fast_turns PRIVATE sextant::experiment)
file(RELATIVE_PATH fast_turns_from_binary ${PROJECT_BINARY_DIR} ${fast_turns_dir})
target_compile_definitions(test_daemon_fast_turns PRIVATE
                           SEXTANT_TEST_FAST_TURNS_FROM_BINARY="${fast_turns_from_binary}")

# As a ROS 2 node sees it: tf, diagnostics, map points and an initial pose, from a Cyclone peer.
daemon_process_test(ros ros_test.cc 300 cyclone_ros_peer)
target_compile_definitions(test_daemon_ros PRIVATE CYCLONE_ROS_PEER="$<TARGET_FILE:cyclone_ros_peer>")

# Signals (SIGHUP, a burst, SIGTERM, SIGINT) in every state of the daemon, and memory over
# reloads.
daemon_process_test(signals signals_test.cc 1200)

# Real hand-held video from the shared data (SEXTANT_DATA): map, replay, accuracy.
daemon_process_test(real_video real_video_test.cc 600 sextant NEEDS_DATA *)
if(SEXTANT_SANITIZE OR SEXTANT_TSAN)
  # Sanitized builds are slower; the wall-clock bounds of a clean stop are the release suite's.
  target_compile_definitions(test_daemon_end_to_end PRIVATE SEXTANT_SANITIZED)
  target_compile_definitions(test_daemon_signals PRIVATE SEXTANT_SANITIZED)
  # 5-10x slower extraction: the fast turns replayed losslessly, every frame located.
  target_compile_definitions(test_daemon_fast_turns PRIVATE SEXTANT_SANITIZED)
endif()

# Rendered rigs (synth --rig), beside the daemon's scene.
get_filename_component(rigs_dir ${scene_dir}/../rigs ABSOLUTE)
add_test(NAME daemon/rig_scenes
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/make_rig_scenes.sh ${scene_tool} ${rigs_dir})
set_tests_properties(daemon/rig_scenes PROPERTIES FIXTURES_SETUP rig_scenes TIMEOUT 900
                     LABELS daemon)

# Several cameras in one daemon: each as a lone daemon tracks it; one lost, the other unslowed;
# a rig better than its best camera, with a camera covered, with one out of sync.
daemon_process_test(cameras cameras_test.cc 300 FIXTURES rig_scenes)
target_link_libraries(test_daemon_cameras PRIVATE sextantd_lib)
file(RELATIVE_PATH rigs_from_binary ${PROJECT_BINARY_DIR} ${rigs_dir})
target_compile_definitions(test_daemon_cameras PRIVATE
                           SEXTANT_TEST_RIGS_FROM_BINARY="${rigs_from_binary}")

# DDS-Security end to end: sextantd and echo from ROS 2's variables, a capture of lo
# (AF_PACKET: root or CAP_NET_RAW, as in CI), enclaves refused before joining.
daemon_process_test(security security_test.cc 300 sextant)
target_link_libraries(test_daemon_security PRIVATE sextant::security)
