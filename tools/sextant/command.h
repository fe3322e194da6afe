// Shared plumbing of the `sextant` subcommands: exit codes and error reporting.
#pragma once

#include <CLI/CLI.hpp>

#include <functional>

namespace sextant::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;  // bad input, I/O failure
inline constexpr int kExitUsage = 2;    // bad command line

// Sets the subcommand's callback to run `body`; InputError and IoError become a logged error
// and exit code 1 (reported through the exit code holder).
void OnRun(CLI::App* command, int* exit_code, std::function<void()> body);

// SIGINT and SIGTERM end a long-running command cleanly (echo, view, record): they only set a
// flag, which the command polls (a signal handler can do nothing else safely).
void StopOnSignals();
bool StopRequested();

void RegisterMapCommands(CLI::App& app, int* exit_code);
void RegisterLocalizeCommands(CLI::App& app, int* exit_code);
void RegisterSynthCommands(CLI::App& app, int* exit_code);
void RegisterEchoCommand(CLI::App& app, int* exit_code);
void RegisterViewCommand(CLI::App& app, int* exit_code);
void RegisterCalibrateCommand(CLI::App& app, int* exit_code);
void RegisterRecordCommand(CLI::App& app, int* exit_code);
void RegisterSecurityCommand(CLI::App& app, int* exit_code);
// `sextant map reconstruct`, under `map`.
void RegisterReconstructCommand(CLI::App* map, int* exit_code);

}  // namespace sextant::cli
