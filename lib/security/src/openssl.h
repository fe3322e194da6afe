// OpenSSL's objects owned by unique_ptr, and its error queue as text: what keystore.cc and
// enclave.cc share.
#pragma once

#include <openssl/bio.h>
#include <openssl/evp.h>
#include <openssl/pkcs7.h>
#include <openssl/x509.h>

#include <filesystem>
#include <memory>
#include <string>

namespace sextant::security::internal {

template <auto Free>
struct Deleter {
  template <typename T>
  void operator()(T* p) const noexcept {
    Free(p);
  }
};
using Bio = std::unique_ptr<BIO, Deleter<BIO_free_all>>;
using Key = std::unique_ptr<EVP_PKEY, Deleter<EVP_PKEY_free>>;
using Certificate = std::unique_ptr<X509, Deleter<X509_free>>;
using Pkcs7 = std::unique_ptr<PKCS7, Deleter<PKCS7_free>>;
using Store = std::unique_ptr<X509_STORE, Deleter<X509_STORE_free>>;

// The oldest error OpenSSL queued (then clears the queue); `fallback` when there is none.
std::string OpenSslError(const std::string& fallback);

// Reads a PEM certificate or key; null when the file is not one (the caller names the file).
Certificate ReadCertificate(const std::filesystem::path& path);
Key ReadPrivateKey(const std::filesystem::path& path);

// The subject as DDS-Security's permissions name it: RFC 2253, "CN=/sextant/sextantd".
std::string SubjectName(const X509* certificate);
// "2036-12-22 10:00:00 UTC"
std::string TimeText(const ASN1_TIME* time);

}  // namespace sextant::security::internal
