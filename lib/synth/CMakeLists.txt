sextant_add_library(synth
  SOURCES src/random.cc src/scene.cc src/render.cc src/trajectory.cc src/rig.cc src/visibility.cc
          src/sparse_model.cc src/dense_cloud.cc src/capture_writer.cc src/board.cc
  DEPS sextant::core sextant::sfm sextant::features opencv_core
  PRIVATE_DEPS sextant::evaluation opencv_imgproc opencv_imgcodecs fmt::fmt)
# The renderer is compute-bound Eigen code that runs ~100x slower unoptimised: Debug builds
# (the sanitizer suite) still optimise it, keeping their debug information and checks.
target_compile_options(sextant_synth PRIVATE $<$<CONFIG:Debug>:-O2>)
