// Which enclave a program uses, the way ROS 2 chooses it (ROS_SECURITY_ENABLE,
// ROS_SECURITY_STRATEGY, ROS_SECURITY_KEYSTORE, ROS_SECURITY_ENCLAVE_OVERRIDE), and the
// checks that stop a program before it joins the network with a missing, expired or wrong
// enclave.
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>

namespace sextant::security {

// The six files of an enclave folder (SROS2's names).
struct EnclaveFiles {
  std::filesystem::path identity_ca;     // identity_ca.cert.pem
  std::filesystem::path certificate;     // cert.pem
  std::filesystem::path private_key;     // key.pem
  std::filesystem::path permissions_ca;  // permissions_ca.cert.pem
  std::filesystem::path governance;      // governance.p7s
  std::filesystem::path permissions;     // permissions.p7s
};
EnclaveFiles EnclaveFilesIn(const std::filesystem::path& dir);

enum class Strategy {
  kEnforce,     // no usable enclave: the program stops before joining the network
  kPermissive,  // no enclave found: run unsecured, with a warning (ROS 2's default)
};

// What the config (dds.security.*) and the command line (--enclave) say; unset fields fall
// back to the environment, as in ROS 2.
struct SecurityOptions {
  std::optional<bool> enable;                     // ROS_SECURITY_ENABLE=true
  std::optional<Strategy> strategy;               // ROS_SECURITY_STRATEGY=Enforce|Permissive
  std::optional<std::filesystem::path> keystore;  // ROS_SECURITY_KEYSTORE
  // With a keystore: the enclave's name in it ("/sextant/sextantd"; the
  // ROS_SECURITY_ENCLAVE_OVERRIDE variable, else the program's default). Without a keystore:
  // the enclave's folder itself (e.g. systemd's $CREDENTIALS_DIRECTORY). Giving one turns
  // security on, enforced, unless enable or strategy say otherwise.
  std::optional<std::string> enclave;
};

// Reads a variable; tests pass their own instead of the process's environment.
using Environment = std::function<std::optional<std::string>(const std::string& name)>;
Environment ProcessEnvironment();

// The enclave a program runs with, or none (security off, or permissive and not found: then
// `warning` says why). Throws InputError naming the variable, field or file when the settings
// are malformed, or when enforced and the enclave is missing, expired or wrong.
struct Resolved {
  std::optional<EnclaveFiles> files;
  std::filesystem::path dir;  // the enclave's folder, when files are set
  std::string warning;
};
Resolved ResolveEnclave(const SecurityOptions& options, const std::string& default_enclave,
                        const Environment& environment = ProcessEnvironment());

// Checks an enclave's files: each present and readable; the certificate current (not before
// its start, not after its end), issued by the identity CA, and matching the key; the
// governance and permissions signed by the permissions CA; a grant for the certificate's
// subject in the permissions, current. Throws InputError naming the file and what is wrong.
void CheckEnclave(const EnclaveFiles& files);

}  // namespace sextant::security
