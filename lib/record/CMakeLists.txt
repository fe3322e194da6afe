# sextant::record: MCAP recordings (ros2 profile) of what Sextant publishes, written here (no
# mcap C++ library in Debian); zlib for the CRC32 the format asks for.
find_package(ZLIB REQUIRED)

sextant_add_library(record
  SOURCES src/mcap_writer.cc src/ros2_recorder.cc src/ros2_schemas.cc
  DEPS sextant::core
  PRIVATE_DEPS ZLIB::ZLIB fmt::fmt)
