#include "command.h"

#include <spdlog/spdlog.h>

#include "sextant/core/error.h"

namespace sextant::cli {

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
