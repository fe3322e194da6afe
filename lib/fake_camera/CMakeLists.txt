# A fake UVC camera at the ioctl level behind sextant::capture's V4l2Device: a test double, and
# the daemon's "fake:" devices for fault tests and trials without hardware. Capture does not
# know about it; the caller hands the device to OpenV4l2.
pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)
sextant_add_library(fake_camera
  SOURCES src/fake_v4l2_device.cc src/fake_v4l2_streaming.cc src/frame_writer.cc
          src/frame_generators.cc src/device_string.cc
  DEPS sextant::capture opencv_core
  PRIVATE_DEPS sextant::core_internal sextant::image opencv_imgproc PkgConfig::TURBOJPEG fmt::fmt)
