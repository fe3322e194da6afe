sextant_add_test(experiment experiment_test
  SOURCES paper_experiment_test.cc run_plots_test.cc
  DEPS sextant::experiment sextant_testing nlohmann_json::nlohmann_json
  NEEDS_DATA PaperExperimentTest.WritesTheTableResultsPlotsAndOverlays)
