# sextant::record: MCAP recordings (ros2 profile) of what Sextant publishes, written here (no
# mcap C++ library in Debian); zlib for the CRC32 the format asks for.
find_package(ZLIB REQUIRED)

# FrameRecorder (camera frames into a folder, for `sextant record`) is here rather than in
# capture, because its PNG writer is imgcodecs, which sextantd must not link (issue 17).
sextant_add_library(record
  SOURCES src/mcap_writer.cc src/ros2_recorder.cc src/ros2_schemas.cc src/frame_recorder.cc
  DEPS sextant::core sextant::capture opencv_core
  PRIVATE_DEPS ZLIB::ZLIB fmt::fmt opencv_imgcodecs)
