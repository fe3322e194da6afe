sextant_add_library(localize
  SOURCES src/p3p.cc src/absolute_pose.cc
  DEPS sextant::core sextant::features sextant::map)
