#include "dds_options.h"

#include <spdlog/spdlog.h>

#include "sextant/dds/publisher.h"
#include "sextant/security/enclave.h"

namespace sextant::cli {

void AddDdsReaderOptions(CLI::App* command, DdsReaderArguments* args) {
  command->add_option("--domain", args->domain, "DDS domain id")
      ->check(CLI::Range(0, dds::kMaxDomainId));
  command
      ->add_option("--camera", args->camera,
                   "camera name, or all: every <camera>/camera_pose found by discovery")
      ->capture_default_str();
  command->add_option("--profiles", args->profiles,
                      "Fast DDS XML profiles file (config/dds/); default: loopback only");
  command->add_option("--discovery-server", args->discovery_server,
                      "Fast DDS Discovery Server(s) host:port[;host:port...] (position = server "
                      "id), instead of ROS_DISCOVERY_SERVER; default: multicast discovery");
  command->add_option("--enclave", args->enclave,
                      "DDS-Security enclave: its name in ROS_SECURITY_KEYSTORE, or without a "
                      "keystore its folder; enforced (default: the ROS_SECURITY_* variables)");
}

dds::SubscriberOptions SubscriberOptionsFrom(const DdsReaderArguments& args,
                                             const std::string& default_enclave) {
  dds::SubscriberOptions options;
  options.domain = args.domain;
  options.camera = args.camera == "all" ? "" : args.camera;
  options.profiles = args.profiles;
  options.discovery_server = args.discovery_server;
  security::SecurityOptions security;
  if (!args.enclave.empty()) security.enclave = args.enclave;
  const security::Resolved resolved = security::ResolveEnclave(security, default_enclave);
  if (!resolved.warning.empty()) spdlog::warn("security: {}", resolved.warning);
  options.enclave = resolved.files;
  return options;
}

}  // namespace sextant::cli
