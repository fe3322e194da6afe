#include "sextant/reconstruct/subprocess.h"

#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <fstream>
#include <sstream>

#include "sextant/core/child_process.h"
#include "sextant/core/error.h"

namespace sextant::reconstruct {

namespace fs = std::filesystem;

std::optional<fs::path> FindProgram(const std::string& name) {
  const auto executable = [](const fs::path& path) {
    std::error_code error;
    return fs::is_regular_file(path, error) && ::access(path.c_str(), X_OK) == 0;
  };
  if (name.empty()) return std::nullopt;
  if (name.find('/') != std::string::npos) {
    if (executable(name)) return fs::path(name);
    return std::nullopt;
  }
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path != nullptr ? path : "");
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    if (dir.empty()) continue;
    const fs::path candidate = fs::path(dir) / name;
    if (executable(candidate)) return candidate;
  }
  return std::nullopt;
}

int RunProcess(const std::vector<std::string>& argv, const fs::path& log,
               const std::vector<std::string>& extra_env) {
  if (argv.empty()) throw InputError("RunProcess: no program");
  ChildOptions options;
  options.extra_env = extra_env;
  options.output_file = log;
  options.append_output = true;
  options.errors_with_output = true;
  options.stdin_from_null = true;
  int error = 0;
  const std::optional<pid_t> pid = SpawnChild(argv, options, &error);
  if (!pid) {
    errno = error;
    ThrowIoError("cannot start " + argv[0], log);
  }
  const std::optional<int> code = WaitForChild(*pid);
  if (!code) ThrowIoError("cannot wait for " + argv[0], log);
  return *code;
}

std::string TailOfFile(const fs::path& path, int lines) {
  std::ifstream in(path);
  std::deque<std::string> last;
  std::string line;
  while (std::getline(in, line)) {
    last.push_back(line);
    if (static_cast<int>(last.size()) > lines) last.pop_front();
  }
  std::string text;
  for (const std::string& l : last) text += "  " + l + "\n";
  return text.empty() ? "  (the log is empty)\n" : text;
}

}  // namespace sextant::reconstruct
