#include "sextant/security/keystore.h"

#include <fmt/format.h>
#include <openssl/bn.h>
#include <openssl/pem.h>
#include <openssl/rand.h>
#include <openssl/x509v3.h>
#include <unistd.h>

#include <algorithm>
#include <ctime>
#include <fstream>
#include <regex>
#include <system_error>

#include "openssl.h"
#include "sextant/core/error.h"

namespace sextant::security {
namespace {

namespace fs = std::filesystem;
using internal::Bio;
using internal::Certificate;
using internal::Key;
using internal::OpenSslError;

constexpr int kMaxValidityDays = 36500;

void CheckValidity(int days, const char* field) {
  if (days < 1 || days > kMaxValidityDays) {
    throw InputError(fmt::format("{}: {} is not 1..{} days", field, days, kMaxValidityDays));
  }
}

Key NewKey() {
  Key key(EVP_EC_gen("prime256v1"));
  if (!key) throw IoError("OpenSSL cannot make an EC key: " + OpenSslError("no reason given"));
  return key;
}

// X.509 v3 for CN=`name`, signed by `issuer_key` under `issuer` (itself when null), with
// basicConstraints as SROS2 sets them (a CA: CA:TRUE; an enclave: CA:FALSE).
Certificate NewCertificate(const std::string& name, EVP_PKEY* key, const X509* issuer,
                           EVP_PKEY* issuer_key, int from_days, int days, bool ca) {
  Certificate cert(X509_new());
  const auto fail = [](const char* what) {
    throw IoError(fmt::format("OpenSSL cannot {}: {}", what, OpenSslError("no reason given")));
  };
  if (!cert || X509_set_version(cert.get(), 2) != 1) fail("make a certificate");
  // A random 159-bit serial, as RFC 5280 advises (positive, at most 20 bytes).
  std::unique_ptr<BIGNUM, internal::Deleter<BN_free>> serial(BN_new());
  if (!serial || BN_rand(serial.get(), 159, BN_RAND_TOP_ANY, BN_RAND_BOTTOM_ANY) != 1 ||
      BN_to_ASN1_INTEGER(serial.get(), X509_get_serialNumber(cert.get())) == nullptr) {
    fail("draw a serial number");
  }
  X509_NAME* subject = X509_get_subject_name(cert.get());
  if (X509_NAME_add_entry_by_txt(subject, "CN", MBSTRING_UTF8,
                                 reinterpret_cast<const unsigned char*>(name.c_str()), -1, -1,
                                 0) != 1) {
    fail("name the certificate");
  }
  if (X509_set_issuer_name(cert.get(),
                           issuer != nullptr ? X509_get_subject_name(issuer) : subject) != 1 ||
      X509_time_adj_ex(X509_getm_notBefore(cert.get()), from_days, 0, nullptr) == nullptr ||
      X509_time_adj_ex(X509_getm_notAfter(cert.get()), from_days + days, 0, nullptr) == nullptr ||
      X509_set_pubkey(cert.get(), key) != 1) {
    fail("fill in the certificate");
  }
  X509V3_CTX context;
  X509V3_set_ctx_nodb(&context);
  X509V3_set_ctx(&context, issuer != nullptr ? const_cast<X509*>(issuer) : cert.get(), cert.get(),
                 nullptr, nullptr, 0);
  X509_EXTENSION* constraints = X509V3_EXT_conf_nid(nullptr, &context, NID_basic_constraints,
                                                    ca ? "critical,CA:TRUE,pathlen:1" : "CA:FALSE");
  if (constraints == nullptr || X509_add_ext(cert.get(), constraints, -1) != 1) {
    X509_EXTENSION_free(constraints);
    fail("add basicConstraints");
  }
  X509_EXTENSION_free(constraints);
  if (X509_sign(cert.get(), issuer_key, EVP_sha256()) == 0) fail("sign the certificate");
  return cert;
}

void WriteText(const fs::path& path, const std::string& text, fs::perms perms) {
  {
    std::ofstream out(path, std::ios::binary);
    out << text;
    out.flush();
    if (!out) ThrowIoError("cannot write", path);
  }
  fs::permissions(path, perms);
}

std::string PemOf(const X509* cert) {
  const Bio out(BIO_new(BIO_s_mem()));
  PEM_write_bio_X509(out.get(), const_cast<X509*>(cert));
  char* data = nullptr;
  const long size = BIO_get_mem_data(out.get(), &data);
  return std::string(data, static_cast<std::size_t>(size));
}

std::string PemOf(EVP_PKEY* key) {
  const Bio out(BIO_new(BIO_s_mem()));
  // PKCS#8, unencrypted: what SROS2 writes and PKI-DH reads.
  PEM_write_bio_PrivateKey(out.get(), key, nullptr, nullptr, 0, nullptr, nullptr);
  char* data = nullptr;
  const long size = BIO_get_mem_data(out.get(), &data);
  return std::string(data, static_cast<std::size_t>(size));
}

constexpr fs::perms kPublic =
    fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read | fs::perms::others_read;
constexpr fs::perms kSecret = fs::perms::owner_read | fs::perms::owner_write;

// S/MIME, detached, text: `openssl smime -sign -text`, as SROS2 signs its documents and as
// Fast DDS's and Cyclone's access control plugins read them.
std::string SignDocument(const std::string& text, X509* signer, EVP_PKEY* key) {
  const int flags = PKCS7_DETACHED | PKCS7_TEXT | PKCS7_STREAM;
  Bio in(BIO_new_mem_buf(text.data(), static_cast<int>(text.size())));
  internal::Pkcs7 p7(PKCS7_sign(signer, key, nullptr, in.get(), flags));
  const Bio out(BIO_new(BIO_s_mem()));
  if (!p7 || SMIME_write_PKCS7(out.get(), p7.get(), in.get(), flags) != 1) {
    throw IoError("OpenSSL cannot sign a document: " + OpenSslError("no reason given"));
  }
  char* data = nullptr;
  const long size = BIO_get_mem_data(out.get(), &data);
  return std::string(data, static_cast<std::size_t>(size));
}

// "2026-12-24T10:00:00" (xs:dateTime in UTC), `days` from now.
std::string XmlTime(int days) {
  const std::time_t t = std::time(nullptr) + static_cast<std::time_t>(days) * 86400;
  std::tm utc{};
  gmtime_r(&t, &utc);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%S", &utc);
  return text;
}

constexpr const char* kXmlHeader =
    "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
    "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" "
    "xsi:noNamespaceSchemaLocation=\"http://www.omg.org/spec/DDS-Security/20170801/";

// SROS2's default governance: no unauthenticated participant, join access control, discovery,
// liveliness and data encrypted, every message signed.
std::string GovernanceXml(const KeystoreOptions& options) {
  return fmt::format(
      "{}omg_shared_ca_governance.xsd\">\n"
      "  <domain_access_rules>\n"
      "    <domain_rule>\n"
      "      <domains>\n"
      "        <id_range>\n"
      "          <min>{}</min>\n"
      "          <max>{}</max>\n"
      "        </id_range>\n"
      "      </domains>\n"
      "      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>\n"
      "      <enable_join_access_control>true</enable_join_access_control>\n"
      "      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>\n"
      "      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>\n"
      "      <rtps_protection_kind>SIGN</rtps_protection_kind>\n"
      "      <topic_access_rules>\n"
      "        <topic_rule>\n"
      "          <topic_expression>*</topic_expression>\n"
      "          <enable_discovery_protection>true</enable_discovery_protection>\n"
      "          <enable_liveliness_protection>true</enable_liveliness_protection>\n"
      "          <enable_read_access_control>true</enable_read_access_control>\n"
      "          <enable_write_access_control>true</enable_write_access_control>\n"
      "          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>\n"
      "          <data_protection_kind>ENCRYPT</data_protection_kind>\n"
      "        </topic_rule>\n"
      "      </topic_access_rules>\n"
      "    </domain_rule>\n"
      "  </domain_access_rules>\n"
      "</dds>\n",
      kXmlHeader, options.min_domain, options.max_domain);
}

std::string TopicList(const char* kind, const std::vector<std::string>& topics) {
  if (topics.empty()) return "";
  std::string xml = fmt::format("        <{}>\n          <topics>\n", kind);
  for (const std::string& topic : topics) {
    xml += fmt::format("            <topic>{}</topic>\n", topic);
  }
  return xml + fmt::format("          </topics>\n        </{}>\n", kind);
}

std::string PermissionsXml(const std::string& name, const std::string& subject,
                           const EnclaveOptions& options) {
  std::string domains;
  for (int id : options.policy.domains) domains += fmt::format("          <id>{}</id>\n", id);
  return fmt::format(
      "{}omg_shared_ca_permissions.xsd\">\n"
      "  <permissions>\n"
      "    <grant name=\"{}\">\n"
      "      <subject_name>{}</subject_name>\n"
      "      <validity>\n"
      "        <not_before>{}</not_before>\n"
      "        <not_after>{}</not_after>\n"
      "      </validity>\n"
      "      <allow_rule>\n"
      "        <domains>\n"
      "{}"
      "        </domains>\n"
      "{}{}"
      "      </allow_rule>\n"
      "      <default>DENY</default>\n"
      "    </grant>\n"
      "  </permissions>\n"
      "</dds>\n",
      kXmlHeader, name, subject, XmlTime(options.valid_from_days),
      XmlTime(options.valid_from_days + options.validity_days), domains,
      TopicList("publish", options.policy.publish),
      TopicList("subscribe", options.policy.subscribe));
}

// A folder written under a temporary name beside `target` and renamed to it when complete;
// removed if anything throws first.
class StagedFolder {
 public:
  explicit StagedFolder(const fs::path& target)
      : target_(target),
        staging_(target.parent_path() /
                 fmt::format(".{}.tmp-{}", target.filename().string(), ::getpid())) {
    fs::remove_all(staging_);
    fs::create_directory(staging_);
    fs::permissions(staging_, fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec |
                                  fs::perms::others_read | fs::perms::others_exec);
  }
  ~StagedFolder() {
    std::error_code ignored;
    if (!committed_) fs::remove_all(staging_, ignored);
  }
  StagedFolder(const StagedFolder&) = delete;
  StagedFolder& operator=(const StagedFolder&) = delete;
  const fs::path& path() const { return staging_; }
  void Commit() {
    fs::rename(staging_, target_);  // replaces an empty folder of that name
    committed_ = true;
  }

 private:
  fs::path target_, staging_;
  bool committed_ = false;
};

// Turns std::filesystem's errors into IoError with the path.
template <typename Body>
auto WithFilesystemErrors(Body body) {
  try {
    return body();
  } catch (const fs::filesystem_error& e) {
    throw IoError(fmt::format("{}: {}", e.path1().string(), e.code().message()));
  }
}

void CheckTopics(const std::vector<std::string>& topics, const char* field) {
  // DDS topic names with DDS-Security's fnmatch wildcards; nothing that needs XML escaping.
  static const std::regex kTopic(R"([A-Za-z0-9_/*?\[\]\-.]{1,255})");
  for (std::size_t i = 0; i < topics.size(); ++i) {
    if (!std::regex_match(topics[i], kTopic)) {
      throw InputError(fmt::format("{}[{}]: '{}' is not a DDS topic name", field, i, topics[i]));
    }
  }
}

}  // namespace

void KeystoreOptions::Check() const {
  if (ca_name.empty() || ca_name.size() > 64) {
    throw InputError(fmt::format("ca_name: '{}' must have 1..64 characters", ca_name));
  }
  CheckValidity(validity_days, "validity_days");
  if (min_domain < 0 || max_domain > 232 || min_domain > max_domain) {
    throw InputError(
        fmt::format("domains: {}..{} is not a range within 0..232", min_domain, max_domain));
  }
}

void EnclavePolicy::Check() const {
  if (domains.empty()) throw InputError("domains: no domain given");
  for (int id : domains) {
    if (id < 0 || id > 232) throw InputError(fmt::format("domains: {} is not 0..232", id));
  }
  CheckTopics(publish, "publish");
  CheckTopics(subscribe, "subscribe");
}

void EnclaveOptions::Check() const {
  CheckValidity(validity_days, "validity_days");
  if (valid_from_days < -kMaxValidityDays || valid_from_days > kMaxValidityDays) {
    throw InputError(fmt::format("valid_from_days: {} is not within {} days of today",
                                 valid_from_days, kMaxValidityDays));
  }
  policy.Check();
}

bool IsValidEnclaveName(const std::string& name) {
  static const std::regex kName(R"((/[A-Za-z0-9_]+)+)");
  return name.size() <= 255 && std::regex_match(name, kName);
}

void CreateKeystore(const fs::path& dir, const KeystoreOptions& options) {
  options.Check();
  WithFilesystemErrors([&] {
    std::error_code error;
    if (fs::exists(dir, error) && !(fs::is_directory(dir) && fs::is_empty(dir))) {
      ThrowInputError(dir, "exists and is not an empty folder; a keystore is made in a new one");
    }
    const fs::path absolute = fs::absolute(dir);
    fs::create_directories(absolute.parent_path());
    StagedFolder staged(absolute);
    const fs::path& root = staged.path();
    const Key key = NewKey();
    const Certificate ca = NewCertificate(options.ca_name, key.get(), nullptr, key.get(), 0,
                                          options.validity_days, true);
    fs::create_directory(root / "public");
    fs::create_directory(root / "private");
    fs::permissions(root / "private", fs::perms::owner_all);
    fs::create_directory(root / "enclaves");
    WriteText(root / "public/ca.cert.pem", PemOf(ca.get()), kPublic);
    WriteText(root / "private/ca.key.pem", PemOf(key.get()), kSecret);
    // One CA for identities and permissions, as `ros2 security create_keystore` does; the links
    // let a keystore with two CAs be used the same way.
    for (const char* role : {"identity_ca", "permissions_ca"}) {
      fs::create_symlink("ca.cert.pem", root / "public" / (std::string(role) + ".cert.pem"));
      fs::create_symlink("ca.key.pem", root / "private" / (std::string(role) + ".key.pem"));
    }
    const std::string governance = GovernanceXml(options);
    WriteText(root / "enclaves/governance.xml", governance, kPublic);
    WriteText(root / "enclaves/governance.p7s", SignDocument(governance, ca.get(), key.get()),
              kPublic);
    staged.Commit();
  });
}

fs::path CreateEnclave(const fs::path& keystore, const std::string& name,
                       const EnclaveOptions& options) {
  if (!IsValidEnclaveName(name)) {
    throw InputError(fmt::format(
        "enclave name: '{}' is not a ROS enclave name (/-separated [A-Za-z0-9_] components, "
        "beginning with /, e.g. /sextant/sextantd)",
        name));
  }
  options.Check();
  return WithFilesystemErrors([&] {
    const auto need = [&](const char* relative) {
      const fs::path path = keystore / relative;
      std::error_code error;
      if (!fs::is_regular_file(path, error)) {
        ThrowInputError(path,
                        "missing: not a keystore (make one with sextant security "
                        "create-keystore or ros2 security create_keystore)");
      }
      return path;
    };
    const fs::path identity_ca_path = need("public/identity_ca.cert.pem");
    const fs::path identity_key_path = need("private/identity_ca.key.pem");
    const fs::path permissions_ca_path = need("public/permissions_ca.cert.pem");
    const fs::path permissions_key_path = need("private/permissions_ca.key.pem");
    need("enclaves/governance.p7s");
    const Certificate identity_ca = internal::ReadCertificate(identity_ca_path);
    if (!identity_ca) ThrowInputError(identity_ca_path, "not a PEM certificate");
    const Key identity_key = internal::ReadPrivateKey(identity_key_path);
    if (!identity_key) ThrowInputError(identity_key_path, "not an unencrypted PEM private key");
    const Certificate permissions_ca = internal::ReadCertificate(permissions_ca_path);
    if (!permissions_ca) ThrowInputError(permissions_ca_path, "not a PEM certificate");
    const Key permissions_key = internal::ReadPrivateKey(permissions_key_path);
    if (!permissions_key) {
      ThrowInputError(permissions_key_path, "not an unencrypted PEM private key");
    }

    const fs::path dir = fs::absolute(keystore) / "enclaves" / name.substr(1);
    std::error_code error;
    if (fs::exists(dir, error)) {
      ThrowInputError(dir, "this enclave exists already; remove it to make it again");
    }
    fs::create_directories(dir.parent_path());
    StagedFolder staged(dir);
    const fs::path& out = staged.path();
    const Key key = NewKey();
    const Certificate cert = NewCertificate(name, key.get(), identity_ca.get(), identity_key.get(),
                                            options.valid_from_days, options.validity_days, false);
    WriteText(out / "key.pem", PemOf(key.get()), kSecret);
    WriteText(out / "cert.pem", PemOf(cert.get()), kPublic);
    const std::string permissions =
        PermissionsXml(name, internal::SubjectName(cert.get()), options);
    WriteText(out / "permissions.xml", permissions, kPublic);
    WriteText(out / "permissions.p7s",
              SignDocument(permissions, permissions_ca.get(), permissions_key.get()), kPublic);
    // Relative links to the keystore's shared files, as SROS2 makes them: enclaves/a/b is
    // three levels below the keystore.
    const std::size_t depth = static_cast<std::size_t>(std::count(name.begin(), name.end(), '/'));
    std::string up;
    for (std::size_t i = 0; i < depth; ++i) up += "../";
    fs::create_symlink(up + "../public/identity_ca.cert.pem", out / "identity_ca.cert.pem");
    fs::create_symlink(up + "../public/permissions_ca.cert.pem", out / "permissions_ca.cert.pem");
    fs::create_symlink(up + "governance.p7s", out / "governance.p7s");
    staged.Commit();
    return dir;
  });
}

}  // namespace sextant::security
