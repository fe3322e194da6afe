sextant_add_test(pipeline ring SOURCES ring_test.cc DEPS sextant::pipeline)
sextant_add_test(pipeline frame_sets SOURCES frame_sets_test.cc DEPS sextant::pipeline)
sextant_add_test(pipeline pipeline SOURCES pipeline_test.cc
  DEPS sextant::pipeline sextant::map sextant_alloc_counter sextant_testing)
