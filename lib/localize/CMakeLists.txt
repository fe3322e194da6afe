sextant_add_library(localize
  SOURCES src/p3p.cc src/absolute_pose.cc src/matcher.cc src/localizer.cc src/evaluation.cc
  DEPS sextant::core sextant::features sextant::map opencv_core
  PRIVATE_DEPS opencv_flann)
