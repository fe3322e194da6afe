// The `--data` option every bench on the shared scenes takes (CI's `../shared/data`), and how
// their results leave: JSON beside the printed table, errors as a message and exit code 1.
#pragma once

#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "sextant/core/atomic_file.h"

namespace sextant::bench {

// Adds `--data DIR`, by default $SEXTANT_DATA; required when that is unset.
inline CLI::Option* AddDataOption(CLI::App& app, std::filesystem::path* data) {
  if (const char* env = std::getenv("SEXTANT_DATA")) *data = env;
  return app.add_option("--data", *data, "the shared data folder (default: $SEXTANT_DATA)")
      ->check(CLI::ExistingDirectory)
      ->required(data->empty());
}

// Writes `json` to `path` (whole or not at all), when a path is given.
inline void WriteJsonReport(const std::string& path, const nlohmann::json& json) {
  if (path.empty()) return;
  const std::string text = json.dump(2);
  WriteFileAtomically(path, [&](std::ostream& out) { out << text << "\n"; });
}

// Runs a bench's work: 0, or 1 after printing why it failed.
template <typename Work>
int RunOrReport(Work&& work) {
  try {
    work();
  } catch (const std::exception& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return 1;
  }
  return 0;
}

}  // namespace sextant::bench
