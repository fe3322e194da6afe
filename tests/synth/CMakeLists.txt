sextant_add_test(synth synth_test
  SOURCES synth_test.cc
  DEPS sextant::synth sextant::evaluation sextant::map_builder sextant::sfm sextant_testing)
