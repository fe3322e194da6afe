# DDS tests: real participants on loopback only (the shipped loopback profile or the built-in
# settings), each test on its own domain in 100..130 (the lead's tests use 140..200).
# input_checks_test uses 210..212.
find_package(fastrtps REQUIRED)
find_package(CycloneDDS REQUIRED)

add_library(sextant_dds_test_util STATIC dds_test_util.cc)
target_link_libraries(sextant_dds_test_util PUBLIC sextant::dds sextant_testing)
target_compile_definitions(sextant_dds_test_util
                           PRIVATE SEXTANT_DDS_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config/dds")
sextant_set_warnings(sextant_dds_test_util)

sextant_add_test(dds dds_test SERIAL
  SOURCES dds_test.cc profiles_test.cc qos_log_test.cc serialized_test.cc discovery_test.cc
  DEPS sextant_dds_test_util sextant_dds_types fastrtps spdlog::spdlog)
# profiles_test and qos_log_test reach the QoS helpers in lib/dds/src.
target_include_directories(test_dds_dds_test PRIVATE ${PROJECT_SOURCE_DIR}/lib/dds/src)

# Links the operator-new counter (counting on the publishing thread only).
sextant_add_test(dds alloc_test SERIAL
  SOURCES alloc_test.cc
  DEPS sextant_dds_test_util sextant_alloc_counter fastrtps)

# Cyclone DDS interop: a C reader built from the same IDL by idlc, run by the test as a child.
idlc_generate(TARGET sextant_cyclone_types FILES ${PROJECT_SOURCE_DIR}/idl/sextant.idl
              DEFAULT_EXTENSIBILITY final)
# The Cyclone side of every interop test: a pose subscriber and the ROS tools (tf2, diagnostics,
# RViz's map and initial pose, odometry), in one program.
add_executable(cyclone_ros_peer cyclone_ros_peer.c)
target_link_libraries(cyclone_ros_peer PRIVATE sextant_cyclone_types CycloneDDS::ddsc)
# The project's warnings on this file only (idlc's generated C is compiled in this target too).
set_source_files_properties(cyclone_ros_peer.c PROPERTIES COMPILE_OPTIONS
                            "-Wall;-Wextra;-Wpedantic;-Wshadow;-Wconversion;$<$<BOOL:${SEXTANT_WERROR}>:-Werror>")
sextant_add_test(dds cyclone_interop_test SERIAL
  SOURCES cyclone_interop_test.cc
  DEPS sextant_dds_test_util)
target_compile_definitions(test_dds_cyclone_interop_test PRIVATE
                           CYCLONE_ROS_PEER="$<TARGET_FILE:cyclone_ros_peer>")
add_dependencies(test_dds_cyclone_interop_test cyclone_ros_peer)

# Runs the built `sextant echo` (found through SEXTANT_BINARY_DIR, which ctest sets).
sextant_add_test(dds echo_test SERIAL
  SOURCES echo_test.cc
  DEPS sextant_dds_test_util nlohmann_json::nlohmann_json)
add_dependencies(test_dds_echo_test sextant)

# The ROS 2 topics (tf, tf_static, diagnostics, map points, initial pose, odometry) against the
# Cyclone peer playing the ROS tools.
sextant_add_test(dds ros_topics_test SERIAL
  SOURCES ros_topics_test.cc
  DEPS sextant_dds_test_util)
target_compile_definitions(test_dds_ros_topics_test PRIVATE
                           CYCLONE_ROS_PEER="$<TARGET_FILE:cyclone_ros_peer>")
add_dependencies(test_dds_ros_topics_test cyclone_ros_peer)

# The odometry ring (lib/dds/src).
sextant_add_test(dds transform_history_test
  SOURCES transform_history_test.cc
  DEPS sextant::dds sextant_testing)
target_include_directories(test_dds_transform_history_test PRIVATE ${PROJECT_SOURCE_DIR}/lib/dds/src)
target_sources(test_dds_transform_history_test PRIVATE ${PROJECT_SOURCE_DIR}/lib/dds/src/transform_history.cc)

# DDS-Security: secured, unsecured, foreign and under-permitted participants, and a secured
# Cyclone peer with Debian's Cyclone security plugins (in libddsc's libddsc0debian/), on domains
# 200..204.
sextant_add_test(dds security_test SERIAL
  SOURCES security_test.cc
  DEPS sextant_dds_test_util sextant_dds_types sextant::security fastrtps)
target_include_directories(test_dds_security_test PRIVATE ${PROJECT_SOURCE_DIR}/lib/dds/src)
target_compile_definitions(test_dds_security_test PRIVATE
  CYCLONE_ROS_PEER="$<TARGET_FILE:cyclone_ros_peer>"
  CYCLONE_SECURITY_PLUGINS="$<TARGET_FILE_DIR:CycloneDDS::ddsc>/libddsc0debian")
add_dependencies(test_dds_security_test cyclone_ros_peer)

# The checks of rt/initialpose and odometry, against a raw Fast DDS writer (domains 210..212).
sextant_add_test(dds input_checks_test SERIAL
  SOURCES input_checks_test.cc
  DEPS sextant_dds_test_util sextant_dds_types fastrtps spdlog::spdlog)
target_include_directories(test_dds_input_checks_test PRIVATE ${PROJECT_SOURCE_DIR}/lib/dds/src)
