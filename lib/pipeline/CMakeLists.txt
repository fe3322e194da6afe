# (while the capture module is being written) 
if(NOT TARGET sextant::capture)
  return()
endif()
sextant_add_library(pipeline
  SOURCES src/frame.cc src/stages.cc src/pipeline.cc
  DEPS sextant::core sextant::features sextant::localize sextant::capture Threads::Threads)
