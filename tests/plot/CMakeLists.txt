sextant_add_test(plot plot_test
  SOURCES chart_test.cc axis_test.cc
  DEPS sextant::plot sextant_testing nlohmann_json::nlohmann_json opencv_imgcodecs)
# axis_test reaches the axis code in lib/plot/src.
target_include_directories(test_plot_plot_test PRIVATE ${PROJECT_SOURCE_DIR}/lib/plot/src)
