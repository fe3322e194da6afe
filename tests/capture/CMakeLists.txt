# The V4L2 source runs against the fake camera (sextant::fake_camera).
sextant_add_test(capture capture_test
  SOURCES replay_test.cc v4l2_test.cc
  DEPS sextant::capture sextant::fake_camera sextant_testing opencv_imgcodecs opencv_imgproc
       opencv_videoio
  NEEDS_DATA ReplayTest.ReplaysTheSharedScene)

# Replaces operator new and malloc to count allocations: its own executable.
sextant_add_test(capture allocation_test
  SOURCES allocation_test.cc
  DEPS sextant::capture sextant::fake_camera sextant_testing opencv_imgcodecs)
