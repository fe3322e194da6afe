#include "command.h"

#include <spdlog/spdlog.h>

#include <csignal>

#include "sextant/core/error.h"

namespace sextant::cli {
namespace {

volatile std::sig_atomic_t stop_requested = 0;
extern "C" void RequestStop(int) { stop_requested = 1; }

}  // namespace

void StopOnSignals() {
  struct sigaction action {};
  action.sa_handler = RequestStop;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

bool StopRequested() { return stop_requested != 0; }

void OnRun(CLI::App* command, int* exit_code, std::function<void()> body) {
  command->callback([exit_code, body = std::move(body)] {
    try {
      body();
      *exit_code = kExitOk;
    } catch (const InputError& e) {
      spdlog::error("{}", e.what());
      *exit_code = kExitFailure;
    } catch (const IoError& e) {
      spdlog::error("{}", e.what());
      *exit_code = kExitFailure;
    }
  });
}

}  // namespace sextant::cli
