sextant_add_library(localize
  SOURCES src/p3p.cc src/gp3p.cc src/absolute_pose.cc src/robust_pose.cc src/generalized_pose.cc
          src/matcher.cc src/forest_search.cc src/local_map.cc src/localizer.cc src/world_pose.cc
          src/frame_camera.cc
  DEPS sextant::core sextant::features sextant::map opencv_core
  PRIVATE_DEPS sextant::core_internal)
# The matchers' inner loop is a byte-wise squared distance that GCC vectorises at -O3 (measured
# by bench_localize_steps).
set_source_files_properties(src/matcher.cc src/forest_search.cc PROPERTIES COMPILE_OPTIONS "-O3")
