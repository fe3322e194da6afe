// `sextant`: the command line of Sextant, with git-style subcommands.
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <exception>
#include <map>

#include "command.h"
#include "sextant/core/version.h"

int main(int argc, char** argv) {
  namespace cli = sextant::cli;
  CLI::App app{"Sextant: camera localization against a prebuilt 3D keypoint map", "sextant"};
  app.set_version_flag("--version", std::string("sextant ") + sextant::kVersion + " (" +
                                        sextant::kGitDescribe + ")");
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}));
  app.require_subcommand(1);
  app.parse_complete_callback([&] {
    spdlog::set_default_logger(spdlog::stderr_color_mt("sextant"));
    spdlog::set_pattern("%^%l%$: %v");
    spdlog::set_level(spdlog::level::from_str(log_level));
  });

  int exit_code = cli::kExitOk;
  cli::RegisterMapCommands(app, &exit_code);
  cli::RegisterLocalizeCommands(app, &exit_code);
  cli::RegisterSynthCommands(app, &exit_code);
  cli::RegisterEchoCommand(app, &exit_code);
  cli::RegisterViewCommand(app, &exit_code);
  cli::RegisterRecordCommand(app, &exit_code);
  cli::RegisterCalibrateCommand(app, &exit_code);
  cli::RegisterSecurityCommand(app, &exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return cli::kExitUsage;
  } catch (const std::exception& e) {
    spdlog::critical("unexpected error: {}", e.what());
    return cli::kExitFailure;
  }
  return exit_code;
}
