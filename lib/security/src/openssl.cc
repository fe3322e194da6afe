#include "openssl.h"

#include <openssl/err.h>
#include <openssl/pem.h>

#include <cstdio>

namespace sextant::security::internal {

std::string OpenSslError(const std::string& fallback) {
  const unsigned long code = ERR_get_error();
  ERR_clear_error();
  if (code == 0) return fallback;
  char text[256];
  ERR_error_string_n(code, text, sizeof text);
  return text;
}

namespace {

Bio OpenForReading(const std::filesystem::path& path) {
  return Bio(BIO_new_file(path.c_str(), "rb"));
}

}  // namespace

Certificate ReadCertificate(const std::filesystem::path& path) {
  const Bio in = OpenForReading(path);
  if (!in) return nullptr;
  return Certificate(PEM_read_bio_X509(in.get(), nullptr, nullptr, nullptr));
}

Key ReadPrivateKey(const std::filesystem::path& path) {
  const Bio in = OpenForReading(path);
  if (!in) return nullptr;
  // No passphrase callback: DDS-Security's PKI-DH reads unencrypted keys, as SROS2 writes them.
  return Key(PEM_read_bio_PrivateKey(in.get(), nullptr, nullptr, const_cast<char*>("")));
}

std::string SubjectName(const X509* certificate) {
  const Bio out(BIO_new(BIO_s_mem()));
  X509_NAME_print_ex(out.get(), X509_get_subject_name(certificate), 0, XN_FLAG_RFC2253);
  char* data = nullptr;
  const long size = BIO_get_mem_data(out.get(), &data);
  return std::string(data, static_cast<std::size_t>(size));
}

std::string TimeText(const ASN1_TIME* time) {
  struct tm t {};
  if (ASN1_TIME_to_tm(time, &t) != 1) return "an unreadable time";
  char text[64];
  std::snprintf(text, sizeof text, "%04d-%02d-%02d %02d:%02d:%02d UTC", t.tm_year + 1900,
                t.tm_mon + 1, t.tm_mday, t.tm_hour, t.tm_min, t.tm_sec);
  return text;
}

}  // namespace sextant::security::internal
