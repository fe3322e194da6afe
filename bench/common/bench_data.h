// The `--data` option every bench on the shared scenes takes (CI's `../shared/data`).
#pragma once

#include <CLI/CLI.hpp>
#include <cstdlib>
#include <filesystem>

namespace sextant::bench {

// Adds `--data DIR`, by default $SEXTANT_DATA; required when that is unset.
inline CLI::Option* AddDataOption(CLI::App& app, std::filesystem::path* data) {
  if (const char* env = std::getenv("SEXTANT_DATA")) *data = env;
  return app.add_option("--data", *data, "the shared data folder (default: $SEXTANT_DATA)")
      ->check(CLI::ExistingDirectory)
      ->required(data->empty());
}

}  // namespace sextant::bench
