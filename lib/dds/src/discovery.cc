#include "sextant/dds/discovery.h"

#include <arpa/inet.h>
#include <fmt/format.h>
#include <netdb.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>

#include <fastdds/rtps/attributes/ServerAttributes.h>
#include <fastrtps/utils/IPLocator.h>
#include <algorithm>
#include <cctype>
#include <cstdlib>

#include "discovery_qos.h"
#include "sextant/core/error.h"

namespace sextant::dds {
namespace {

std::string Lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

// The IPv4 address of `host` (a dotted quad or a name); throws InputError.
std::string ResolveIpv4(const std::string& host, std::string_view field) {
  in_addr address{};
  if (inet_pton(AF_INET, host.c_str(), &address) == 1) return host;
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* found = nullptr;
  if (const int error = getaddrinfo(host.c_str(), nullptr, &hints, &found); error != 0) {
    throw InputError(fmt::format("{}: cannot resolve host '{}' to an IPv4 address: {}", field, host,
                                 gai_strerror(error)));
  }
  char text[INET_ADDRSTRLEN] = {};
  inet_ntop(AF_INET, &reinterpret_cast<const sockaddr_in*>(found->ai_addr)->sin_addr, text,
            sizeof(text));
  freeaddrinfo(found);
  return text;
}

DiscoveryServer ParseEntry(std::string_view entry, int id, std::string_view field,
                           bool require_port) {
  const std::string at = fmt::format("{}: server {} '{}'", field, id, entry);
  if (entry.find('[') != std::string_view::npos ||
      std::count(entry.begin(), entry.end(), ':') > 1) {
    throw InputError(at + ": IPv6 is not supported (Sextant's DDS transport is UDPv4)");
  }
  DiscoveryServer server;
  server.id = id;
  const std::size_t colon = entry.find(':');
  server.host = std::string(entry.substr(0, colon));
  if (server.host.empty()) throw InputError(at + ": no host (host:port)");
  if (colon == std::string_view::npos) {
    if (require_port) throw InputError(at + ": no port (host:port, e.g. 127.0.0.1:11811)");
  } else {
    const std::string_view port = entry.substr(colon + 1);
    if (port.empty()) throw InputError(at + ": no port after ':' (host:port)");
    if (port.size() > 5 ||
        !std::all_of(port.begin(), port.end(), [](char c) { return c >= '0' && c <= '9'; })) {
      throw InputError(at + ": the port is not a number 1..65535");
    }
    server.port = std::stoi(std::string(port));
    if (server.port < 1 || server.port > 65535) {
      throw InputError(fmt::format("{}: port {} is not in 1..65535", at, server.port));
    }
  }
  server.ipv4 = ResolveIpv4(server.host, field);
  return server;
}

}  // namespace

std::vector<DiscoveryServer> ParseDiscoveryServers(std::string_view list, std::string_view field,
                                                   bool require_port) {
  std::vector<DiscoveryServer> servers;
  int id = 0;
  for (std::size_t start = 0;; ++id) {
    const std::size_t end = std::min(list.find(';', start), list.size());
    std::string_view entry = list.substr(start, end - start);
    while (!entry.empty() && std::isspace(static_cast<unsigned char>(entry.front()))) {
      entry.remove_prefix(1);
    }
    while (!entry.empty() && std::isspace(static_cast<unsigned char>(entry.back()))) {
      entry.remove_suffix(1);
    }
    if (!entry.empty()) {
      if (id > kMaxDiscoveryServerId) {
        throw InputError(fmt::format("{}: more than {} entries (a server's id is one byte)", field,
                                     kMaxDiscoveryServerId + 1));
      }
      servers.push_back(ParseEntry(entry, id, field, require_port));
    }
    if (end == list.size()) break;
    start = end + 1;
  }
  if (servers.empty()) {
    throw InputError(fmt::format("{}: '{}' names no server (host:port;host:port...)", field, list));
  }
  return servers;
}

DiscoveryChoice ChooseDiscovery(const std::string& option, std::string_view field,
                                bool super_client) {
  DiscoveryChoice choice;
  const char* variable = std::getenv(kDiscoveryServerVariable);
  if (!option.empty()) {
    choice.field = std::string(field);
    choice.servers = ParseDiscoveryServers(option, field, /*require_port=*/true);
  } else if (variable != nullptr && *variable != '\0') {
    choice.field = kDiscoveryServerVariable;
    choice.servers = ParseDiscoveryServers(variable, kDiscoveryServerVariable,
                                           /*require_port=*/false);
  } else {
    return choice;  // simple discovery; ROS_SUPER_CLIENT means nothing then
  }
  // Fast DDS 2.9 itself does not read ROS_SUPER_CLIENT (measured: docs/daemon.md).
  const char* super_variable = std::getenv(kSuperClientVariable);
  if (super_variable != nullptr && *super_variable != '\0') {
    const std::string value = Lower(super_variable);
    if (value == "true" || value == "1" || value == "yes" || value == "on") {
      choice.super_client = true;
    } else if (value != "false" && value != "0" && value != "no" && value != "off") {
      throw InputError(fmt::format("{}: '{}' is none of true, false, 1, 0", kSuperClientVariable,
                                   super_variable));
    }
  }
  choice.super_client = choice.super_client || super_client;
  return choice;
}

void CheckServersOnLoopback(const DiscoveryChoice& choice) {
  for (const DiscoveryServer& server : choice.servers) {
    if (server.ipv4.rfind("127.", 0) != 0) {
      throw InputError(fmt::format(
          "{}: server {} '{}' ({}) is not on loopback, and the built-in settings use loopback "
          "only: set allow_lan (dds.allow_lan) or use a profiles file",
          choice.field, server.id, server.host, server.ipv4));
    }
  }
}

namespace internal {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::rtps::DiscoveryProtocol_t;
using eprosima::fastrtps::rtps::IPLocator;
using eprosima::fastrtps::rtps::Locator_t;

DiscoveryChoice CheckedDiscovery(const std::string& option, bool super_client, bool loopback_only) {
  DiscoveryChoice choice = ChooseDiscovery(option, "discovery_server", super_client);
  if (loopback_only) CheckServersOnLoopback(choice);
  return choice;
}

void ApplyDiscovery(const DiscoveryChoice& choice, bool loopback_only,
                    fdds::DomainParticipantQos* qos) {
  if (choice.servers.empty()) return;
  auto& builtin = qos->wire_protocol().builtin;
  auto& config = builtin.discovery_config;
  if (config.discoveryProtocol != DiscoveryProtocol_t::SIMPLE) {
    if (choice.field == kDiscoveryServerVariable) {
      spdlog::debug("DDS: {} ignored: the profiles file chooses the discovery protocol",
                    kDiscoveryServerVariable);
      return;
    }
    throw InputError(fmt::format(
        "{}: the profiles file's participant already chooses its discovery (not SIMPLE); set the "
        "servers there or drop this option",
        choice.field));
  }
  config.discoveryProtocol =
      choice.super_client ? DiscoveryProtocol_t::SUPER_CLIENT : DiscoveryProtocol_t::CLIENT;
  config.m_DiscoveryServers.clear();
  for (const DiscoveryServer& server : choice.servers) {
    eprosima::fastdds::rtps::RemoteServerAttributes remote;
    eprosima::fastdds::rtps::get_server_client_default_guidPrefix(server.id, remote.guidPrefix);
    Locator_t locator;
    locator.kind = LOCATOR_KIND_UDPv4;
    IPLocator::setIPv4(locator, server.ipv4);
    locator.port = static_cast<std::uint32_t>(server.port);
    remote.metatrafficUnicastLocatorList.push_back(locator);
    config.m_DiscoveryServers.push_back(remote);
  }
  // Only the servers: no multicast announcements, and nothing sent to the initial peers.
  builtin.initialPeersList.clear();
  builtin.metatrafficMulticastLocatorList.clear();
  if (loopback_only && builtin.metatrafficUnicastLocatorList.empty()) {
    // Port 0: Fast DDS gives it the participant's well-known discovery port. Without an explicit
    // unicast locator it would add its defaults, a multicast listener among them.
    Locator_t unicast;
    unicast.kind = LOCATOR_KIND_UDPv4;
    IPLocator::setIPv4(unicast, "127.0.0.1");
    builtin.metatrafficUnicastLocatorList.push_back(unicast);
  }
}

}  // namespace internal
}  // namespace sextant::dds
