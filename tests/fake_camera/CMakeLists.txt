# The fake camera itself: its ioctls, and the devices "fake:" strings describe.
sextant_add_test(fake_camera fake_camera_test
  SOURCES fake_v4l2_device_test.cc device_string_test.cc
  DEPS sextant::fake_camera sextant::capture sextant_testing opencv_imgcodecs
  NEEDS_DATA DeviceStringTest.FakeCameraOnTheSharedScene)
