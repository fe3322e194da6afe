sextant_add_library(capture
  SOURCES src/frame_source.cc src/replay.cc src/v4l2.cc src/v4l2_device.cc
  DEPS sextant::core opencv_core
  PRIVATE_DEPS sextant::core_internal sextant::image spdlog::spdlog fmt::fmt)
