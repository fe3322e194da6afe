#include "dds_options.h"

#include "sextant/dds/publisher.h"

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
}

dds::SubscriberOptions SubscriberOptionsFrom(const DdsReaderArguments& args) {
  dds::SubscriberOptions options;
  options.domain = args.domain;
  options.camera = args.camera == "all" ? "" : args.camera;
  options.profiles = args.profiles;
  options.discovery_server = args.discovery_server;
  return options;
}

}  // namespace sextant::cli
