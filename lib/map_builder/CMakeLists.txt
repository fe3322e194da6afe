# Building a map offline from an SfM model and its images (Lin et al. 2013), its report and
# exports: everything the tracker does not need.
sextant_add_library(map_builder
  SOURCES src/options.cc src/builder.cc src/view_matching.cc src/descriptor_aggregation.cc
          src/point_refinement.cc
          src/report.cc src/export.cc src/map_build.cc
  DEPS sextant::map sextant::sfm sextant::features
  PRIVATE_DEPS sextant::plot nlohmann_json::nlohmann_json opencv_core spdlog::spdlog)
