sextant_add_library(sfm
  SOURCES src/reconstruction.cc src/colmap.cc src/colmap_text.cc src/colmap_binary.cc
          src/bundler.cc src/image_size.cc src/ply.cc src/normals.cc
          src/model_statistics.cc
  DEPS sextant::core
  PRIVATE_DEPS sextant::core_internal nanoflann::nanoflann opencv_imgcodecs)
