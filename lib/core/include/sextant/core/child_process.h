// Starting another program without a shell (COLMAP, sextantd under test, a DDS peer): its
// argv, more environment, where its output goes. One home for posix_spawn and waitpid.
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace sextant {

struct ChildOptions {
  std::vector<std::string> extra_env;  // "NAME=value", after this process's environment
  // stdout: a file (created; appended to with append_output) or a descriptor; neither: this
  // process's own.
  std::filesystem::path output_file;
  bool append_output = false;
  int output_fd = -1;
  // stderr: with stdout, a descriptor of its own, or (neither) this process's own.
  bool errors_with_output = false;
  int errors_fd = -1;
  bool stdin_from_null = false;
  // The child starts with no signal blocked, whatever this thread blocks (sextantd's tests
  // block the signals they send).
  bool unblock_signals = true;
};

// The child's pid, or nullopt with *error the errno of the failure (a missing program).
std::optional<pid_t> SpawnChild(const std::vector<std::string>& argv, const ChildOptions& options,
                                int* error);

// waitpid's status as one code: the exit code, or 128 + the signal that ended it.
int ExitCodeOf(int wait_status);

// Waits for the child to end; its ExitCodeOf, or nullopt (errno set) when it cannot be waited
// for.
std::optional<int> WaitForChild(pid_t pid);

}  // namespace sextant
