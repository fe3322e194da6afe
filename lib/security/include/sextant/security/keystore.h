// Makes SROS2's keystore (ROS 2's `ros2 security create_keystore` / `create_enclave` layout),
// so that a keystore made here works with ROS 2 nodes and one made by `ros2 security` works
// with Sextant:
//   public/ca.cert.pem, identity_ca.cert.pem -> ca.cert.pem, permissions_ca.cert.pem -> ca.cert.pem
//   private/ca.key.pem, identity_ca.key.pem -> ca.key.pem, permissions_ca.key.pem -> ca.key.pem
//   enclaves/governance.xml, governance.p7s
//   enclaves/<name>/cert.pem key.pem permissions.xml permissions.p7s
//                   identity_ca.cert.pem permissions_ca.cert.pem governance.p7s (links)
// Keys are EC prime256v1, certificates X.509 v3 signed with SHA-256, and the documents S/MIME
// (PKCS#7, detached, text) signed by the permissions CA, as SROS2 makes them.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace sextant::security {

struct KeystoreOptions {
  std::string ca_name = "sextant CA";  // the CA certificate's common name
  int validity_days = 3650;            // of the CA certificate, 1..36500
  // Domains the governance covers (DDS-Security's domain_rule). 0..230 as SROS2's: Cyclone DDS
  // refuses a governance naming a domain above 230 (Fast DDS takes up to 232).
  int min_domain = 0;
  int max_domain = 230;
  void Check() const;  // throws InputError naming the field
};

// What one enclave may do: the DDS topics (rt/<camera>/pose, not ROS's /<camera>/pose) it may
// publish and subscribe to, on the given domains. Names may hold DDS-Security's fnmatch
// wildcards. Everything else is denied.
struct EnclavePolicy {
  std::vector<int> domains = {0};
  std::vector<std::string> publish;
  std::vector<std::string> subscribe;
  void Check() const;  // throws InputError naming the field
};

struct EnclaveOptions {
  int validity_days = 3650;  // of the certificate and the permissions grant, 1..36500
  // When the validity starts, in days from now: negative for a start in the past (how the
  // tests make an expired enclave), positive for one issued ahead of its use.
  int valid_from_days = 0;
  EnclavePolicy policy;
  void Check() const;
};

// A ROS enclave name: '/'-separated path components of [A-Za-z0-9_], beginning with '/'
// ("/sextant/sextantd"). ROS 2's rule, so that `ros2 security` accepts the same names.
bool IsValidEnclaveName(const std::string& name);

// Creates the keystore in `dir`, which must not exist or be empty. Everything is written
// under a temporary name beside it and renamed into place when complete: an error leaves
// nothing behind. Throws InputError (options, a folder that is not empty) or IoError.
void CreateKeystore(const std::filesystem::path& dir, const KeystoreOptions& options);

// Creates enclaves/<name>/ in the keystore (made by CreateKeystore or `ros2 security`): a key,
// a certificate for CN=<name> signed by the identity CA, and permissions signed by the
// permissions CA. An existing enclave of that name is refused. The same all-or-nothing
// writing. Returns the enclave's folder.
std::filesystem::path CreateEnclave(const std::filesystem::path& keystore, const std::string& name,
                                    const EnclaveOptions& options);

}  // namespace sextant::security
