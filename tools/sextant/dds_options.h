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
  std::string enclave;  // DDS-Security: a name in the keystore, or an enclave folder
};

// --domain, --camera, --profiles, --discovery-server and --enclave.
void AddDdsReaderOptions(CLI::App* command, DdsReaderArguments* args);
// Unchecked: the caller adds what else it reads, then calls Check(). Resolves the enclave as
// ROS 2 does (ROS_SECURITY_* variables, `default_enclave` such as /sextant/echo) and checks it:
// InputError, before anything joins the network, when enforced and missing or broken.
dds::SubscriberOptions SubscriberOptionsFrom(const DdsReaderArguments& args,
                                             const std::string& default_enclave);

}  // namespace sextant::cli
