#include "sextant/security/enclave.h"

#include <fmt/format.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/x509_vfy.h>
#include <openssl/x509v3.h>

#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <regex>
#include <system_error>

#include "openssl.h"
#include "sextant/core/error.h"
#include "sextant/security/keystore.h"

namespace sextant::security {
namespace {

namespace fs = std::filesystem;
using internal::Bio;
using internal::Certificate;
using internal::OpenSslError;

void CheckReadable(const fs::path& path, const char* role) {
  std::error_code error;
  if (!fs::exists(path, error)) {
    ThrowInputError(path, fmt::format("missing: the enclave has no {}", role));
  }
  std::ifstream in(path, std::ios::binary);
  if (!fs::is_regular_file(path, error) || !in) {
    ThrowInputError(path, fmt::format("cannot read the {} (permissions?)", role));
  }
}

Certificate LoadCertificate(const fs::path& path, const char* role) {
  CheckReadable(path, role);
  Certificate cert = internal::ReadCertificate(path);
  if (!cert) ThrowInputError(path, fmt::format("the {} is not a PEM certificate", role));
  if (X509_cmp_current_time(X509_get0_notBefore(cert.get())) >= 0) {
    ThrowInputError(path, fmt::format("the {} is not valid before {}", role,
                                      internal::TimeText(X509_get0_notBefore(cert.get()))));
  }
  if (X509_cmp_current_time(X509_get0_notAfter(cert.get())) <= 0) {
    ThrowInputError(path, fmt::format("the {} expired on {}", role,
                                      internal::TimeText(X509_get0_notAfter(cert.get()))));
  }
  return cert;
}

// The signed text of an S/MIME document, verified against `ca`; throws naming `path`.
std::string VerifiedDocument(const fs::path& path, const char* role, X509* ca) {
  CheckReadable(path, role);
  const Bio in(BIO_new_file(path.c_str(), "rb"));
  BIO* content = nullptr;
  internal::Pkcs7 p7(in ? SMIME_read_PKCS7(in.get(), &content) : nullptr);
  const Bio content_owner(content);
  if (!p7) {
    ThrowInputError(path, fmt::format("the {} is not an S/MIME signed document: {}", role,
                                      OpenSslError("unreadable")));
  }
  internal::Store store(X509_STORE_new());
  X509_STORE_add_cert(store.get(), ca);
  // Any purpose: a permissions CA need not carry S/MIME key usages (SROS2's has none).
  X509_STORE_set_purpose(store.get(), X509_PURPOSE_ANY);
  const Bio out(BIO_new(BIO_s_mem()));
  if (PKCS7_verify(p7.get(), nullptr, store.get(), content, out.get(), PKCS7_TEXT) != 1) {
    ThrowInputError(path, fmt::format("the {} is not signed by the permissions CA "
                                      "(permissions_ca.cert.pem): {}",
                                      role, OpenSslError("the signature does not verify")));
  }
  char* data = nullptr;
  const long size = BIO_get_mem_data(out.get(), &data);
  return std::string(data, static_cast<std::size_t>(size));
}

std::string WithoutSpaces(std::string text) {
  std::erase_if(text, [](char c) { return c == ' ' || c == '\n' || c == '\t' || c == '\r'; });
  return text;
}

// xs:dateTime ("2036-12-22T10:00:00", optionally with fractions or a zone, read as UTC) to
// seconds since the epoch; nullopt when unreadable.
std::optional<std::time_t> ParseXmlTime(const std::string& text) {
  std::tm t{};
  if (std::sscanf(text.c_str(), "%d-%d-%dT%d:%d:%d", &t.tm_year, &t.tm_mon, &t.tm_mday, &t.tm_hour,
                  &t.tm_min, &t.tm_sec) != 6) {
    return std::nullopt;
  }
  t.tm_year -= 1900;
  t.tm_mon -= 1;
  return timegm(&t);
}

// The grant for `subject` in a permissions document, checked to be current.
void CheckGrant(const std::string& document, const std::string& subject, const fs::path& path) {
  static const std::regex kGrant(R"(<grant[^>]*>([\s\S]*?)</grant>)");
  static const std::regex kSubject(R"(<subject_name>([\s\S]*?)</subject_name>)");
  static const std::regex kNotBefore(R"(<not_before>\s*([^<\s]+)\s*</not_before>)");
  static const std::regex kNotAfter(R"(<not_after>\s*([^<\s]+)\s*</not_after>)");
  for (auto it = std::sregex_iterator(document.begin(), document.end(), kGrant);
       it != std::sregex_iterator(); ++it) {
    const std::string grant = (*it)[1];
    std::smatch m;
    if (!std::regex_search(grant, m, kSubject) || WithoutSpaces(m[1]) != WithoutSpaces(subject)) {
      continue;
    }
    const std::time_t now = std::time(nullptr);
    if (std::regex_search(grant, m, kNotBefore)) {
      const auto t = ParseXmlTime(m[1]);
      if (!t)
        ThrowInputError(path, fmt::format("the grant's not_before '{}' is unreadable", m[1].str()));
      if (*t > now)
        ThrowInputError(
            path, fmt::format("the grant for {} is not valid before {}", subject, m[1].str()));
    }
    if (std::regex_search(grant, m, kNotAfter)) {
      const auto t = ParseXmlTime(m[1]);
      if (!t)
        ThrowInputError(path, fmt::format("the grant's not_after '{}' is unreadable", m[1].str()));
      if (*t <= now)
        ThrowInputError(path, fmt::format("the grant for {} expired on {}", subject, m[1].str()));
    }
    return;
  }
  ThrowInputError(path, fmt::format("no grant for {}, the subject of cert.pem: these are "
                                    "another enclave's permissions",
                                    subject));
}

}  // namespace

EnclaveFiles EnclaveFilesIn(const fs::path& dir) {
  return {dir / "identity_ca.cert.pem",    dir / "cert.pem",       dir / "key.pem",
          dir / "permissions_ca.cert.pem", dir / "governance.p7s", dir / "permissions.p7s"};
}

Environment ProcessEnvironment() {
  return [](const std::string& name) -> std::optional<std::string> {
    const char* value = std::getenv(name.c_str());
    if (value == nullptr) return std::nullopt;
    return std::string(value);
  };
}

void CheckEnclave(const EnclaveFiles& files) {
  const Certificate identity_ca = LoadCertificate(files.identity_ca, "identity CA certificate");
  const Certificate cert = LoadCertificate(files.certificate, "certificate");
  if (X509_verify(cert.get(), X509_get0_pubkey(identity_ca.get())) != 1) {
    ERR_clear_error();
    ThrowInputError(files.certificate,
                    "not issued by the identity CA of the enclave (identity_ca.cert.pem): a "
                    "certificate of another keystore?");
  }
  CheckReadable(files.private_key, "private key");
  const internal::Key key = internal::ReadPrivateKey(files.private_key);
  if (!key) ThrowInputError(files.private_key, "not an unencrypted PEM private key");
  if (X509_check_private_key(cert.get(), key.get()) != 1) {
    ERR_clear_error();
    ThrowInputError(files.private_key, "does not match cert.pem (the key of another enclave?)");
  }
  const Certificate permissions_ca =
      LoadCertificate(files.permissions_ca, "permissions CA certificate");
  VerifiedDocument(files.governance, "governance", permissions_ca.get());
  const std::string permissions =
      VerifiedDocument(files.permissions, "permissions", permissions_ca.get());
  CheckGrant(permissions, internal::SubjectName(cert.get()), files.permissions);
}

Resolved ResolveEnclave(const SecurityOptions& options, const std::string& default_enclave,
                        const Environment& environment) {
  const bool explicit_enclave = options.enclave.has_value();
  bool enable = explicit_enclave;
  if (options.enable) {
    enable = *options.enable;
  } else if (const auto value = environment("ROS_SECURITY_ENABLE"); value && !explicit_enclave) {
    enable = *value == "true";  // rcl's rule: exactly "true"
  }
  if (!enable) return {};

  Strategy strategy = explicit_enclave ? Strategy::kEnforce : Strategy::kPermissive;
  if (options.strategy) {
    strategy = *options.strategy;
  } else if (const auto value = environment("ROS_SECURITY_STRATEGY"); value && !value->empty()) {
    // rcl reads anything but Enforce as permissive; a typo must not silently turn security
    // off, so other values are refused.
    if (*value == "Enforce") {
      strategy = Strategy::kEnforce;
    } else if (*value == "Permissive") {
      strategy = Strategy::kPermissive;
    } else {
      throw InputError(
          fmt::format("ROS_SECURITY_STRATEGY: '{}' is neither Enforce nor Permissive", *value));
    }
  }

  std::optional<fs::path> keystore = options.keystore;
  if (!keystore) {
    if (const auto value = environment("ROS_SECURITY_KEYSTORE"); value && !value->empty()) {
      keystore = *value;
    }
  }
  fs::path dir;
  std::string missing;
  if (keystore) {
    std::string name = default_enclave;
    const char* field = "the default enclave";
    if (options.enclave) {
      name = *options.enclave;
      field = "enclave";
    } else if (const auto value = environment("ROS_SECURITY_ENCLAVE_OVERRIDE");
               value && !value->empty()) {
      name = *value;
      field = "ROS_SECURITY_ENCLAVE_OVERRIDE";
    }
    if (!IsValidEnclaveName(name)) {
      throw InputError(
          fmt::format("{}: '{}' is not an enclave name (e.g. /sextant/sextantd)", field, name));
    }
    dir = *keystore / "enclaves" / name.substr(1);
    std::error_code error;
    if (!fs::is_directory(dir, error)) {
      missing = fmt::format("{}: no enclave {} in the keystore {}", dir.string(), name,
                            keystore->string());
    }
  } else if (explicit_enclave) {
    dir = *options.enclave;
    std::error_code error;
    if (!fs::is_directory(dir, error)) missing = dir.string() + ": no such enclave folder";
  } else {
    missing = "ROS_SECURITY_KEYSTORE is not set: no keystore to find the enclave in";
  }
  if (!missing.empty()) {
    if (strategy == Strategy::kEnforce) {
      throw InputError("security is enforced, but " + missing);
    }
    Resolved unsecured;
    unsecured.warning = missing + "; running WITHOUT security (ROS_SECURITY_STRATEGY=Permissive)";
    return unsecured;
  }
  Resolved resolved;
  resolved.files = EnclaveFilesIn(dir);
  resolved.dir = dir;
  CheckEnclave(*resolved.files);
  return resolved;
}

}  // namespace sextant::security
