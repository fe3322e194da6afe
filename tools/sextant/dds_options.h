// The DDS reader options that `sextant echo` and `sextant view` share, and the subscriber they
// give.
#pragma once

#include <CLI/CLI.hpp>

#include <string>

#include "sextant/dds/subscriber.h"

namespace sextant::cli {

struct DdsReaderArguments {
  int domain = 0;
  std::string camera = "all";  // or one camera's name
  std::string profiles;        // Fast DDS XML profiles; empty: loopback only
  // Fast DDS Discovery Server(s) host:port[;...]; empty: ROS_DISCOVERY_SERVER, else multicast
  std::string discovery_server;
};

// --domain, --camera, --profiles and --discovery-server.
void AddDdsReaderOptions(CLI::App* command, DdsReaderArguments* args);
// Unchecked: the caller adds what else it reads, then calls Check().
dds::SubscriberOptions SubscriberOptionsFrom(const DdsReaderArguments& args);

}  // namespace sextant::cli
