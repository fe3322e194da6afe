sextant_add_library(experiment
  SOURCES src/paper_experiment.cc src/run_plots.cc
  DEPS sextant::core sextant::evaluation
  PRIVATE_DEPS sextant::localize sextant::map_builder sextant::sfm sextant::features sextant::plot
               nlohmann_json::nlohmann_json opencv_imgcodecs opencv_imgproc)
