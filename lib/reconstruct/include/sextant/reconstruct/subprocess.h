// Running another program (COLMAP) without a shell: an argv vector, its output to a log file.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace sextant::reconstruct {

// The program's path: `name` itself when it holds a '/', else the first match in $PATH;
// nullopt when there is no executable file.
std::optional<std::filesystem::path> FindProgram(const std::string& name);

// Runs argv (argv[0] a path) with `extra_env` ("NAME=value") added to the environment,
// stdout and stderr appended to `log`, and waits. Returns the exit code, 128 + the signal
// when killed. Throws IoError when it cannot be started.
int RunProcess(const std::vector<std::string>& argv, const std::filesystem::path& log,
               const std::vector<std::string>& extra_env = {});

// The last `lines` lines of a text file, indented, for error messages ("(the log is empty)").
std::string TailOfFile(const std::filesystem::path& path, int lines);

}  // namespace sextant::reconstruct
