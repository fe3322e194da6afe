// Loopback helpers of the tests and benchmarks that watch DDS on the wire: a port nobody uses,
// and a capture of the UDP datagrams sent on lo to one DDS domain's ports (what a packet
// capture on the robot would see). The capture needs root or CAP_NET_RAW (AF_PACKET), as CI
// has. Header-only, so that bench/ uses it without the GoogleTest library.
#pragma once

#include <arpa/inet.h>
#include <linux/if_packet.h>
#include <net/ethernet.h>
#include <net/if.h>
#include <netinet/in.h>
#include <netinet/ip.h>
#include <netinet/udp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

namespace sextant::testing {

// A port on 127.0.0.1 that nobody uses now (the kernel's pick, released again);
// `type` SOCK_STREAM or SOCK_DGRAM.
inline int FreeLoopbackPort(int type) {
  const int s = socket(AF_INET, type, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(s, reinterpret_cast<sockaddr*>(&address), sizeof(address));
  socklen_t size = sizeof(address);
  getsockname(s, reinterpret_cast<sockaddr*>(&address), &size);
  close(s);
  return ntohs(address.sin_port);
}

struct Datagram {
  std::uint32_t destination = 0;  // IPv4 address, host order
  int port = 0;                   // destination port
  std::size_t ip_bytes = 0;       // the whole IP packet
  std::string_view payload;       // the UDP payload (valid during the call)
};

// Hands `sink` (on its own thread) every UDP datagram sent on lo to the RTPS ports of `domain`
// (7400 + 250 * domain, 250 ports) or to `extra_port` (> 0), once each.
class LoopbackCapture {
 public:
  using Sink = std::function<void(const Datagram&)>;
  LoopbackCapture(int domain, int extra_port, Sink sink)
      : first_port_(7400 + 250 * domain), extra_port_(extra_port), sink_(std::move(sink)) {
    fd_ = socket(AF_PACKET, SOCK_DGRAM, htons(ETH_P_IP));
    if (fd_ < 0) {
      error_ = errno;
      return;
    }
    sockaddr_ll address{};
    address.sll_family = AF_PACKET;
    address.sll_protocol = htons(ETH_P_IP);
    address.sll_ifindex = static_cast<int>(if_nametoindex("lo"));
    if (bind(fd_, reinterpret_cast<sockaddr*>(&address), sizeof(address)) != 0) {
      error_ = errno;
      close(fd_);
      fd_ = -1;
      return;
    }
    thread_ = std::thread([this] { Run(); });
  }
  ~LoopbackCapture() {
    Stop();
    if (fd_ >= 0) close(fd_);
  }
  LoopbackCapture(const LoopbackCapture&) = delete;
  LoopbackCapture& operator=(const LoopbackCapture&) = delete;

  bool open() const { return fd_ >= 0; }
  int error() const { return error_; }  // errno when it could not open
  // Stops capturing: the sink is not called after this returns.
  void Stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }

 private:
  void Run() {
    std::vector<char> buffer(65536);
    while (!stop_) {
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, 50) <= 0) continue;
      sockaddr_ll from{};
      socklen_t size = sizeof(from);
      const ssize_t n =
          recvfrom(fd_, buffer.data(), buffer.size(), 0, reinterpret_cast<sockaddr*>(&from), &size);
      if (n < static_cast<ssize_t>(sizeof(iphdr))) continue;
      if (from.sll_pkttype == PACKET_OUTGOING) continue;  // lo shows each datagram twice
      const auto* ip = reinterpret_cast<const iphdr*>(buffer.data());
      if (ip->protocol != IPPROTO_UDP) continue;
      const std::size_t header = static_cast<std::size_t>(ip->ihl) * 4;
      if (static_cast<std::size_t>(n) < header + sizeof(udphdr)) continue;
      const auto* udp = reinterpret_cast<const udphdr*>(buffer.data() + header);
      Datagram datagram;
      datagram.port = ntohs(udp->dest);
      const bool domain_port = datagram.port >= first_port_ && datagram.port < first_port_ + 250;
      if (!domain_port && !(extra_port_ > 0 && datagram.port == extra_port_)) continue;
      datagram.destination = ntohl(ip->daddr);
      datagram.ip_bytes = ntohs(ip->tot_len);
      const std::size_t start = header + sizeof(udphdr);
      datagram.payload =
          std::string_view(buffer.data() + start, static_cast<std::size_t>(n) - start);
      sink_(datagram);
    }
  }

  int first_port_, extra_port_;
  Sink sink_;
  int fd_ = -1;
  int error_ = 0;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// The payloads a capture saw, for tests that look for bytes sent in the clear.
class PayloadLog {
 public:
  LoopbackCapture::Sink Sink() {
    return [this](const Datagram& d) {
      std::lock_guard lock(mutex_);
      payloads_.emplace_back(d.payload);
    };
  }
  std::size_t size() const {
    std::lock_guard lock(mutex_);
    return payloads_.size();
  }
  // Payloads holding `bytes`.
  std::size_t CountHolding(std::string_view bytes) const {
    std::lock_guard lock(mutex_);
    std::size_t n = 0;
    for (const std::string& payload : payloads_) n += payload.find(bytes) != std::string::npos;
    return n;
  }

 private:
  mutable std::mutex mutex_;
  std::vector<std::string> payloads_;
};

}  // namespace sextant::testing
