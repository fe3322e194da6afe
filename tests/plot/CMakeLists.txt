sextant_add_test(plot plot_test
  SOURCES chart_test.cc
  DEPS sextant::plot sextant_testing nlohmann_json::nlohmann_json opencv_imgcodecs)
