// CheckEnclave's refusals, each naming the file, and how ResolveEnclave picks the enclave from
// the options and ROS 2's variables.
#include "sextant/security/enclave.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <map>

#include "sextant/security/keystore.h"
#include "sextant/testing/data.h"
#include "sextant/testing/errors.h"

namespace sextant::security {
namespace {

namespace fs = std::filesystem;
using sextant::testing::InputErrorOf;
using sextant::testing::ScratchDir;
using ::testing::HasSubstr;

EnclaveOptions Options(int valid_from_days = 0, int validity_days = 3650) {
  EnclaveOptions options;
  options.policy.publish = {"rt/sextant/pose"};
  options.valid_from_days = valid_from_days;
  options.validity_days = validity_days;
  return options;
}

class EnclaveTest : public ::testing::Test {
 protected:
  void SetUp() override {
    CreateKeystore(keystore_, {});
    good_ = CreateEnclave(keystore_, "/sextant/sextantd", Options());
  }
  // A copy of the good enclave (links resolved) with `file` taken from `from`.
  fs::path Mixed(const std::string& file, const fs::path& from) {
    const fs::path dir = scratch_ / ("mixed-" + file);
    fs::create_directories(dir);
    for (const auto& entry : fs::directory_iterator(good_)) {
      fs::copy_file(entry.path(), dir / entry.path().filename());  // follows the links
    }
    fs::copy_file(from / file, dir / file, fs::copy_options::overwrite_existing);
    return dir;
  }

  ScratchDir scratch_;
  fs::path keystore_ = scratch_ / "keystore";
  fs::path good_;
};

TEST_F(EnclaveTest, AGoodEnclavePasses) { EXPECT_NO_THROW(CheckEnclave(EnclaveFilesIn(good_))); }

TEST_F(EnclaveTest, AMissingFileIsNamed) {
  for (const char* file : {"cert.pem", "key.pem", "identity_ca.cert.pem", "governance.p7s",
                           "permissions.p7s", "permissions_ca.cert.pem"}) {
    const fs::path dir = Mixed("cert.pem", good_);
    fs::remove(dir / file);
    EXPECT_THAT(InputErrorOf([&] { CheckEnclave(EnclaveFilesIn(dir)); }),
                HasSubstr((dir / file).string() + ": missing"))
        << file;
    fs::remove_all(dir);
  }
}

TEST_F(EnclaveTest, AnExpiredOrNotYetValidCertificateIsRefused) {
  const fs::path expired = CreateEnclave(keystore_, "/old", Options(-10, 2));
  EXPECT_THAT(InputErrorOf([&] { CheckEnclave(EnclaveFilesIn(expired)); }),
              HasSubstr((expired / "cert.pem").string() + ": the certificate expired on "));
  const fs::path early = CreateEnclave(keystore_, "/early", Options(3));
  EXPECT_THAT(InputErrorOf([&] { CheckEnclave(EnclaveFilesIn(early)); }),
              HasSubstr("cert.pem: the certificate is not valid before "));
}

TEST_F(EnclaveTest, AnotherEnclavesKeyCertificateOrPermissionsAreRefused) {
  const fs::path other = CreateEnclave(keystore_, "/other", Options());
  EXPECT_THAT(InputErrorOf([&] { CheckEnclave(EnclaveFilesIn(Mixed("key.pem", other))); }),
              HasSubstr("key.pem: does not match cert.pem"));
  EXPECT_THAT(InputErrorOf([&] { CheckEnclave(EnclaveFilesIn(Mixed("permissions.p7s", other))); }),
              HasSubstr("permissions.p7s: no grant for CN=/sextant/sextantd"));
}

TEST_F(EnclaveTest, AnotherKeystoresFilesAreRefused) {
  const fs::path foreign_keystore = scratch_ / "foreign";
  CreateKeystore(foreign_keystore, {});
  const fs::path foreign = CreateEnclave(foreign_keystore, "/sextant/sextantd", Options());
  EXPECT_THAT(InputErrorOf([&] { CheckEnclave(EnclaveFilesIn(Mixed("cert.pem", foreign))); }),
              HasSubstr("cert.pem: not issued by the identity CA"));
  EXPECT_THAT(InputErrorOf([&] { CheckEnclave(EnclaveFilesIn(Mixed("governance.p7s", foreign))); }),
              HasSubstr("governance.p7s: the governance is not signed by the permissions CA"));
}

TEST_F(EnclaveTest, ADocumentChangedAfterSigningIsRefused) {
  const fs::path dir = Mixed("cert.pem", good_);
  std::string text = sextant::testing::ReadFile(dir / "permissions.p7s");
  const std::size_t at = text.find("<default>DENY</default>");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 23, "<default>ALLOW</default>");
  fs::remove(dir / "permissions.p7s");
  sextant::testing::WriteText(dir / "permissions.p7s", text);
  EXPECT_THAT(InputErrorOf([&] { CheckEnclave(EnclaveFilesIn(dir)); }),
              HasSubstr("permissions.p7s: the permissions is not signed by the permissions CA"));
  sextant::testing::WriteText(dir / "governance.p7s", "not S/MIME");
  EXPECT_THAT(InputErrorOf([&] { CheckEnclave(EnclaveFilesIn(dir)); }),
              HasSubstr("governance.p7s: the governance is not an S/MIME signed document"));
}

// An environment of the test's own.
Environment Env(std::map<std::string, std::string> values) {
  return [values](const std::string& name) -> std::optional<std::string> {
    const auto found = values.find(name);
    if (found == values.end()) return std::nullopt;
    return found->second;
  };
}

TEST_F(EnclaveTest, TheEnvironmentChoosesAsInRos2) {
  const std::string keystore = keystore_.string();
  // Off unless ROS_SECURITY_ENABLE is exactly "true".
  EXPECT_FALSE(ResolveEnclave({}, "/sextant/sextantd", Env({})).files);
  EXPECT_FALSE(
      ResolveEnclave({}, "/sextant/sextantd",
                     Env({{"ROS_SECURITY_ENABLE", "1"}, {"ROS_SECURITY_KEYSTORE", keystore}}))
          .files);
  Resolved on =
      ResolveEnclave({}, "/sextant/sextantd",
                     Env({{"ROS_SECURITY_ENABLE", "true"}, {"ROS_SECURITY_KEYSTORE", keystore}}));
  ASSERT_TRUE(on.files);
  EXPECT_EQ(on.dir, keystore_ / "enclaves/sextant/sextantd");
  // The override names another enclave; permissive and missing: unsecured, with a warning.
  const Resolved missing = ResolveEnclave({}, "/sextant/sextantd",
                                          Env({{"ROS_SECURITY_ENABLE", "true"},
                                               {"ROS_SECURITY_KEYSTORE", keystore},
                                               {"ROS_SECURITY_ENCLAVE_OVERRIDE", "/nobody"}}));
  EXPECT_FALSE(missing.files);
  EXPECT_THAT(missing.warning, HasSubstr("no enclave /nobody in the keystore"));
  EXPECT_THAT(missing.warning, HasSubstr("WITHOUT security"));
  // Enforced and missing: stops, naming the folder.
  EXPECT_THAT(InputErrorOf([&] {
                ResolveEnclave({}, "/sextant/sextantd",
                               Env({{"ROS_SECURITY_ENABLE", "true"},
                                    {"ROS_SECURITY_STRATEGY", "Enforce"},
                                    {"ROS_SECURITY_KEYSTORE", keystore},
                                    {"ROS_SECURITY_ENCLAVE_OVERRIDE", "/nobody"}}));
              }),
              HasSubstr("security is enforced, but " + (keystore_ / "enclaves/nobody").string()));
  EXPECT_THAT(InputErrorOf([&] {
                ResolveEnclave(
                    {}, "/x",
                    Env({{"ROS_SECURITY_ENABLE", "true"}, {"ROS_SECURITY_STRATEGY", "Enforce"}}));
              }),
              HasSubstr("ROS_SECURITY_KEYSTORE is not set"));
  EXPECT_THAT(InputErrorOf([&] {
                ResolveEnclave(
                    {}, "/x",
                    Env({{"ROS_SECURITY_ENABLE", "true"}, {"ROS_SECURITY_STRATEGY", "enforce"}}));
              }),
              HasSubstr("ROS_SECURITY_STRATEGY: 'enforce' is neither Enforce nor Permissive"));
  EXPECT_THAT(InputErrorOf([&] {
                ResolveEnclave({}, "/x",
                               Env({{"ROS_SECURITY_ENABLE", "true"},
                                    {"ROS_SECURITY_KEYSTORE", keystore},
                                    {"ROS_SECURITY_ENCLAVE_OVERRIDE", "relative/name"}}));
              }),
              HasSubstr("ROS_SECURITY_ENCLAVE_OVERRIDE: 'relative/name' is not an enclave name"));
}

TEST_F(EnclaveTest, TheOptionsWinOverTheEnvironment) {
  const auto env = Env({{"ROS_SECURITY_ENABLE", "true"},
                        {"ROS_SECURITY_KEYSTORE", "/nowhere"},
                        {"ROS_SECURITY_ENCLAVE_OVERRIDE", "/nobody"}});
  SecurityOptions options;
  options.keystore = keystore_;
  options.enclave = "/sextant/sextantd";
  EXPECT_EQ(ResolveEnclave(options, "/x", env).dir, good_);
  // An enclave folder given without a keystore (systemd's credentials folder), enforced.
  SecurityOptions folder;
  folder.enclave = good_.string();
  EXPECT_EQ(ResolveEnclave(folder, "/x", Env({})).dir, good_);
  folder.enclave = (scratch_ / "absent").string();
  EXPECT_THAT(InputErrorOf([&] { ResolveEnclave(folder, "/x", Env({})); }),
              HasSubstr("absent: no such enclave folder"));
  // enable: false turns it off whatever the environment says.
  SecurityOptions off;
  off.enable = false;
  EXPECT_FALSE(ResolveEnclave(off, "/x", env).files);
  // A broken enclave stops even a permissive program: it was found, so it was meant.
  const fs::path expired = CreateEnclave(keystore_, "/old", Options(-10, 2));
  SecurityOptions permissive;
  permissive.enclave = expired.string();
  permissive.strategy = Strategy::kPermissive;
  EXPECT_THAT(InputErrorOf([&] { ResolveEnclave(permissive, "/x", Env({})); }),
              HasSubstr("expired on"));
}

}  // namespace
}  // namespace sextant::security
