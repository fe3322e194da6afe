# Keystores and enclaves: real files, checked with this library and with the openssl command
# line, which is how ROS 2's tools read them.
sextant_add_test(security security_test
  SOURCES keystore_test.cc enclave_test.cc
  DEPS sextant::security sextant_testing)
target_compile_definitions(test_security_security_test PRIVATE
  SEXTANT_SROS2_KEYSTORE_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/make_sros2_keystore.sh")
