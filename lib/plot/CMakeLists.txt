sextant_add_library(plot
  SOURCES src/chart.cc src/axis.cc src/style.cc src/layout.cc src/render.cc
  DEPS sextant::core
  PRIVATE_DEPS PkgConfig::CAIRO nlohmann_json::nlohmann_json)
