pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)
sextant_add_library(capture
  SOURCES src/frame_source.cc src/replay.cc src/v4l2.cc src/v4l2_device.cc
          src/fake_v4l2_device.cc
  DEPS sextant::core opencv_core
  PRIVATE_DEPS sextant::core_internal sextant::image opencv_imgproc PkgConfig::TURBOJPEG spdlog::spdlog fmt::fmt)
