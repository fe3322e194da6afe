// Every UDP payload sent on lo to the RTPS ports of one DDS domain (7400 + 250 * domain, 250
// ports) while the capture runs: what a packet capture on the robot would see. Needs root or
// CAP_NET_RAW (AF_PACKET), as CI has.
#pragma once

#include <arpa/inet.h>
#include <linux/if_packet.h>
#include <net/ethernet.h>
#include <net/if.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cstdint>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

namespace sextant::testing {

class LoopbackCapture {
 public:
  explicit LoopbackCapture(int domain) : first_port_(7400 + 250 * domain) {
    fd_ = socket(AF_PACKET, SOCK_RAW, htons(ETH_P_ALL));
    if (fd_ < 0) {
      error_ = errno;
      return;
    }
    sockaddr_ll address{};
    address.sll_family = AF_PACKET;
    address.sll_protocol = htons(ETH_P_ALL);
    address.sll_ifindex = static_cast<int>(if_nametoindex("lo"));
    if (bind(fd_, reinterpret_cast<sockaddr*>(&address), sizeof address) != 0) {
      error_ = errno;
      close(fd_);
      fd_ = -1;
      return;
    }
    thread_ = std::thread([this] { Run(); });
  }
  ~LoopbackCapture() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    if (fd_ >= 0) close(fd_);
  }
  bool open() const { return fd_ >= 0; }
  int error() const { return error_; }  // errno when it could not open
  // Stops capturing; then payloads() is stable.
  void Stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }
  const std::vector<std::string>& payloads() const { return payloads_; }
  // Payloads holding `bytes`.
  std::size_t CountHolding(const std::string& bytes) const {
    std::size_t n = 0;
    for (const std::string& payload : payloads_) n += payload.find(bytes) != std::string::npos;
    return n;
  }

 private:
  void Run() {
    std::vector<char> buffer(70000);
    while (!stop_) {
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, 50) <= 0) continue;
      const ssize_t n = recv(fd_, buffer.data(), buffer.size(), 0);
      // lo frames: a 14-byte Ethernet header, IPv4, UDP.
      if (n < 14 + 20 + 8) continue;
      const char* ip = buffer.data() + 14;
      if ((ip[0] >> 4) != 4 || ip[9] != IPPROTO_UDP) continue;
      const std::size_t ip_length = static_cast<std::size_t>(ip[0] & 0x0f) * 4;
      const char* udp = ip + ip_length;
      std::uint16_t port;
      std::memcpy(&port, udp + 2, 2);
      port = ntohs(port);
      if (port < first_port_ || port >= first_port_ + 250) continue;
      const char* payload = udp + 8;
      const char* end = buffer.data() + n;
      if (payload < end) payloads_.emplace_back(payload, end);
    }
  }

  int fd_ = -1;
  int error_ = 0;
  int first_port_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  std::vector<std::string> payloads_;
};

}  // namespace sextant::testing
