// Fast DDS Discovery Server, for a fleet or a Wi-Fi network where multicast discovery does not
// scale: each participant is a CLIENT of one or more servers (`fast-discovery-server`) and
// multicast discovery is off. The servers are given as ROS 2 gives them: ROS_DISCOVERY_SERVER,
// a semicolon-separated list in which an entry's position is the server's id.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace sextant::dds {

inline constexpr const char* kDiscoveryServerVariable = "ROS_DISCOVERY_SERVER";
inline constexpr const char* kSuperClientVariable = "ROS_SUPER_CLIENT";
inline constexpr int kDefaultDiscoveryServerPort = 11811;  // Fast DDS's and ROS 2's
inline constexpr int kMaxDiscoveryServerId = 255;          // one byte of the server's GUID

struct DiscoveryServer {
  int id = 0;        // the position in the list: GUID prefix 44.53.<id>.5f.45.50.52.4f.53.49.4d.41
  std::string host;  // as given: an IPv4 address or a name
  std::string ipv4;  // what it resolved to (dotted quad)
  int port = kDefaultDiscoveryServerPort;  // UDP
};

// Parses "host:port;host:port" (an empty entry keeps its id unused, as in ROS 2). Hosts are IPv4
// addresses or names resolved now (getaddrinfo, IPv4). With require_port an entry without
// ":port" is refused; without, it gets 11811, as ROS_DISCOVERY_SERVER's entries do. Throws
// InputError starting with `field` (the option or the variable): no port, a port out of
// 1..65535, an unresolvable host, an IPv6 address, more than 256 entries, none at all.
std::vector<DiscoveryServer> ParseDiscoveryServers(std::string_view list, std::string_view field,
                                                   bool require_port);

// What a participant's discovery is.
struct DiscoveryChoice {
  std::vector<DiscoveryServer> servers;  // empty: simple discovery (multicast)
  // SUPER_CLIENT: the servers send it every participant's and endpoint's discovery data, not
  // only those matching its own endpoints (what `sextant echo --camera all` needs to list the
  // cameras' writers).
  bool super_client = false;
  std::string field;  // where the servers came from: the option's name or ROS_DISCOVERY_SERVER
};

// The option (config or command line, `field` names it; it must give ports) wins; when it is
// empty, ROS_DISCOVERY_SERVER from the environment as ROS 2 reads it. With servers either way,
// ROS_SUPER_CLIENT (true/1/yes/on, false/0/no/off, any case) or super_client asks for
// SUPER_CLIENT. Throws InputError naming the option or the variable.
DiscoveryChoice ChooseDiscovery(const std::string& option, std::string_view field,
                                bool super_client = false);

// Throws InputError (starting with `field`) when a server is not on 127.0.0.0/8: with the
// built-in loopback-only settings no other address is reachable (allow_lan or a profiles file
// reaches them).
void CheckServersOnLoopback(const DiscoveryChoice& choice);

}  // namespace sextant::dds
