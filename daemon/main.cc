// sextantd: the Sextant tracker daemon. See config/sextant.yaml and docs/daemon.md.
#include <spdlog/pattern_formatter.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "config.h"
#include "daemon.h"
#include "sextant/core/error.h"
#include "sextant/core/version.h"

namespace {

// "<3>" style prefixes: journald reads them as the line's priority (sd-daemon(3)).
class SyslogPriorityFlag : public spdlog::custom_flag_formatter {
 public:
  void format(const spdlog::details::log_msg& msg, const std::tm&,
              spdlog::memory_buf_t& dest) override {
    static constexpr const char* kPriority[] = {"<7>", "<7>", "<6>", "<4>", "<3>", "<2>", "<6>"};
    const char* p = kPriority[static_cast<int>(msg.level)];
    dest.append(p, p + 3);
  }
  std::unique_ptr<custom_flag_formatter> clone() const override {
    return std::make_unique<SyslogPriorityFlag>();
  }
};

void SetUpLogging(const std::string& level) {
  auto logger = spdlog::stderr_logger_mt("sextantd");
  auto formatter = std::make_unique<spdlog::pattern_formatter>();
  // Under systemd the journal adds time and program name; a terminal gets them from us.
  if (std::getenv("JOURNAL_STREAM") != nullptr) {
    formatter->add_flag<SyslogPriorityFlag>('*').set_pattern("%*%v");
  } else {
    formatter->set_pattern("%Y-%m-%d %H:%M:%S.%e sextantd %^%l%$: %v");
  }
  logger->set_formatter(std::move(formatter));
  logger->set_level(spdlog::level::from_str(level));
  logger->flush_on(spdlog::level::info);
  spdlog::set_default_logger(logger);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "sextantd: tracks a camera against a 3D keypoint map and publishes its pose over DDS",
      "sextantd"};
  app.set_version_flag("--version", std::string("sextantd ") + sextant::kVersion + " (" +
                                        sextant::kGitDescribe + ")");
  std::string config_file = "/etc/sextant/sextant.yaml";
  sextant::daemon::Overrides o;
  std::string map, fps, level, enclave;
  std::vector<std::string> replays, devices, names;
  int domain = -1, wait_for_readers = -1;
  bool check_only = false;
  app.add_option("-c,--config", config_file, "configuration file (YAML)")->capture_default_str();
  app.add_option("--map", map, "map file, instead of the config's `map`");
  CLI::Option* replay = app.add_option("--replay", replays,
                                       "replay a folder, rgb.txt list or video instead of a "
                                       "camera; repeated: one camera each")
                            ->expected(1)
                            ->take_all();
  CLI::Option* device =
      app.add_option(
             "--device", devices,
             "V4L2 camera (or fake:FRAMES?... for the fake camera) instead of the config's source; "
             "repeated: one camera each")
          ->expected(1)
          ->take_all();
  app.add_option("--fps", fps,
                 "replay (or camera) rate: a number, or 'max' for as fast as possible");
  app.add_option("--dds-domain", domain, "DDS domain id, instead of the config's dds.domain");
  std::string discovery_server;
  app.add_option("--discovery-server", discovery_server,
                 "Fast DDS Discovery Server(s) host:port[;host:port...], instead of the config's "
                 "dds.discovery_server and ROS_DISCOVERY_SERVER");
  CLI::Option* name = app.add_option("--camera-name", names,
                                     "camera name (topic prefix) of the --replay or --device "
                                     "before it, instead of the config's")
                          ->expected(1)
                          ->take_all();
  app.add_option("--wait-for-readers", wait_for_readers,
                 "start tracking once N pose readers have matched (deterministic replays)");
  app.add_option("--enclave", enclave,
                 "DDS-Security enclave: its name in the keystore (ROS_SECURITY_KEYSTORE or "
                 "dds.security.keystore), or without a keystore its folder (e.g. systemd's %d); "
                 "enforced");
  app.add_option("--log-level", level, "trace, debug, info, warn, error or off");
  app.add_flag("--check-config", check_only, "validate the configuration and exit");
  CLI11_PARSE(app, argc, argv);
  if (!map.empty()) o.map = map;
  // The cameras in command-line order: each source starts one, a name names the one before it.
  std::size_t next_replay = 0, next_device = 0, next_name = 0;
  for (const CLI::Option* option : app.parse_order()) {
    if (option == replay || option == device) {
      // A name given before any source waits for it.
      const bool named_first =
          o.cameras.size() == 1 && !o.cameras[0].replay && !o.cameras[0].device;
      if (!named_first) o.cameras.emplace_back();
      if (option == replay) o.cameras.back().replay = replays[next_replay++];
      if (option == device) o.cameras.back().device = devices[next_device++];
    } else if (option == name) {
      if (o.cameras.empty()) o.cameras.emplace_back();
      if (o.cameras.back().name) {
        std::fprintf(stderr, "--camera-name: '%s' and '%s' both name camera %zu\n",
                     o.cameras.back().name->c_str(), names[next_name].c_str(), o.cameras.size());
        return 2;
      }
      o.cameras.back().name = names[next_name++];
    }
  }
  if (!fps.empty()) o.fps = fps;
  if (domain >= 0) o.dds_domain = domain;
  if (!discovery_server.empty()) o.discovery_server = discovery_server;
  if (!level.empty()) o.log_level = level;
  if (wait_for_readers >= 0) o.wait_for_readers = wait_for_readers;
  if (!enclave.empty()) o.enclave = enclave;

  sextant::daemon::DaemonConfig config;
  try {
    config = sextant::daemon::LoadConfig(config_file);
    sextant::daemon::ApplyOverrides(o, &config);
  } catch (const sextant::InputError& e) {
    SetUpLogging("info");
    spdlog::error("configuration: {}", e.what());
    return 1;
  }
  SetUpLogging(config.log_level);
  // Before anything joins the network: an enforced enclave that is missing, expired or wrong
  // stops sextantd here.
  try {
    if (const std::string warning = sextant::daemon::ResolveSecurity(&config); !warning.empty()) {
      spdlog::warn("security: {}", warning);
    }
  } catch (const sextant::InputError& e) {
    spdlog::error("security: {}", e.what());
    return 1;
  }
  if (config.dds.enclave) {
    spdlog::info("security: DDS-Security on, enclave {}",
                 config.dds.enclave->certificate.parent_path().string());
  }
  if (check_only) {
    if (const std::string missing = sextant::daemon::CheckSourceDecoders(config);
        !missing.empty()) {
      spdlog::error("configuration: {}", missing);
      return 1;
    }
    spdlog::info("configuration {} is valid", config_file);
    return 0;
  }
  spdlog::info("sextantd {} starting with {}", sextant::kVersion, config_file);
  return sextant::daemon::Run(config);
}
