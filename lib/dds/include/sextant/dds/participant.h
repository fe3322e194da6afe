// One DDS participant that several publishers share: sextantd's cameras all publish through
// one, as a ROS 2 process with several nodes does (one discovery, one set of sockets).
#pragma once

#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "sextant/security/enclave.h"

namespace sextant::dds {

struct ParticipantOptions {
  int domain = 0;  // 0..kMaxDomainId
  // The Fast DDS XML profiles file (PublisherOptions::profiles); empty: the built-in settings.
  std::filesystem::path profiles;
  bool allow_lan = false;  // only with built-in settings: all interfaces instead of loopback
  // Fast DDS Discovery Server(s), "host:port[;host:port...]", position = server id
  // (sextant/dds/discovery.h): a CLIENT of them, multicast discovery off. Empty:
  // ROS_DISCOVERY_SERVER when set, else multicast discovery.
  std::string discovery_server;
  std::string name = "sextant";  // the participant's name in discovery (e.g. Fast DDS Monitor)
  // DDS-Security (PKI-DH, Access-Permissions, AES-GCM-GMAC) with these files; none: unsecured.
  // security::ResolveEnclave chooses and checks them.
  std::optional<security::EnclaveFiles> enclave;
  void Check() const;  // throws InputError naming the field
};

class Participant {
 public:
  // Throws InputError (options, profiles file) or IoError (Fast DDS refused).
  static std::shared_ptr<Participant> Create(const ParticipantOptions& options);
  ~Participant();  // deletes the participant and every entity left in it
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  const ParticipantOptions& options() const;

  struct Impl;  // lib/dds/src/participant_impl.h: what publishers create their entities with
  Impl& impl() { return *impl_; }

 private:
  explicit Participant(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace sextant::dds
