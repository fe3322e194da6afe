# sextant::security: SROS2 keystores and enclaves (DDS-Security's PKI-DH, Access-Permissions
# and AES-GCM-GMAC files), with OpenSSL from Debian. No DDS here: lib/dds hands the files to
# Fast DDS.
find_package(OpenSSL REQUIRED)
sextant_add_library(security
  SOURCES src/openssl.cc src/keystore.cc src/enclave.cc
  DEPS sextant::core
  PRIVATE_DEPS OpenSSL::Crypto fmt::fmt)
