sextant_add_library(pipeline
  SOURCES src/frame.cc src/stages.cc src/pipeline.cc src/frame_sets.cc
  DEPS sextant::core sextant::features sextant::localize sextant::capture Threads::Threads)
