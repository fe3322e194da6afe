# Offline evaluation: pose lists and TUM trajectories, errors against a ground truth and a run's
# evaluation (`sextant eval`, the benches, the experiments). Nothing here runs in the tracker.
sextant_add_library(evaluation
  SOURCES src/pose_list.cc src/tum_trajectory.cc src/pose_error.cc src/run_evaluation.cc
          src/evaluate_run.cc src/rotation_scale.cc
  DEPS sextant::core
  PRIVATE_DEPS sextant::core_internal fmt::fmt nlohmann_json::nlohmann_json)
