sextant_add_library(plot
  SOURCES src/chart.cc src/render.cc
  DEPS sextant::core
  PRIVATE_DEPS PkgConfig::CAIRO nlohmann_json::nlohmann_json)
