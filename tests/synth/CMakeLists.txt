sextant_add_test(synth synth_test
  SOURCES synth_test.cc
  DEPS sextant::synth sextant::evaluation sextant::map_builder sextant::sfm sextant_testing)
# rig.yaml is read as sextantd reads its config.
find_package(yaml-cpp REQUIRED)
sextant_add_test(synth rig_test
  SOURCES rig_test.cc
  DEPS sextant::synth sextant::evaluation yaml-cpp opencv_imgcodecs sextant_testing)
