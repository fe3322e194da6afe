// Keystores made by CreateKeystore and CreateEnclave, read back by this library and by the
// openssl command line (how ROS 2's tools check them), and the folders left after errors.
#include "sextant/security/keystore.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>

#include "sextant/security/enclave.h"
#include "sextant/testing/data.h"
#include "sextant/testing/errors.h"
#include "sextant/testing/run_command.h"

namespace sextant::security {
namespace {

namespace fs = std::filesystem;
using sextant::testing::InputErrorOf;
using sextant::testing::RunCommand;
using sextant::testing::ScratchDir;
using ::testing::HasSubstr;

EnclaveOptions PoseWriter() {
  EnclaveOptions options;
  options.policy.domains = {0, 7};
  options.policy.publish = {"rt/sextant/pose", "sextant/status"};
  options.policy.subscribe = {"rt/initialpose"};
  return options;
}

TEST(KeystoreTest, HasSros2sLayoutWithRelativeLinksAndPrivateKeys) {
  ScratchDir scratch;
  const fs::path keystore = scratch / "keystore";
  CreateKeystore(keystore, {});
  const fs::path enclave = CreateEnclave(keystore, "/sextant/sextantd", PoseWriter());
  EXPECT_EQ(enclave, fs::absolute(keystore) / "enclaves/sextant/sextantd");
  for (const char* file : {"public/ca.cert.pem", "private/ca.key.pem", "enclaves/governance.xml",
                           "enclaves/governance.p7s"}) {
    EXPECT_TRUE(fs::is_regular_file(keystore / file)) << file;
  }
  EXPECT_EQ(fs::read_symlink(keystore / "public/identity_ca.cert.pem"), "ca.cert.pem");
  EXPECT_EQ(fs::read_symlink(keystore / "private/permissions_ca.key.pem"), "ca.key.pem");
  EXPECT_EQ(fs::read_symlink(enclave / "identity_ca.cert.pem"),
            "../../../public/identity_ca.cert.pem");
  EXPECT_EQ(fs::read_symlink(enclave / "governance.p7s"), "../../governance.p7s");
  for (const char* file : {"cert.pem", "key.pem", "permissions.xml", "permissions.p7s",
                           "identity_ca.cert.pem", "permissions_ca.cert.pem", "governance.p7s"}) {
    EXPECT_TRUE(fs::is_regular_file(enclave / file)) << file;  // links followed
  }
  const auto group_or_others = fs::perms::group_all | fs::perms::others_all;
  EXPECT_EQ(fs::status(enclave / "key.pem").permissions() & group_or_others, fs::perms::none);
  EXPECT_EQ(fs::status(keystore / "private/ca.key.pem").permissions() & group_or_others,
            fs::perms::none);
  EXPECT_EQ(fs::status(keystore / "private").permissions() & group_or_others, fs::perms::none);
  EXPECT_NO_THROW(CheckEnclave(EnclaveFilesIn(enclave)));
  // Nothing of the staging is left beside the results.
  for (const auto& entry : fs::recursive_directory_iterator(scratch.path())) {
    EXPECT_THAT(entry.path().filename().string(), ::testing::Not(HasSubstr(".tmp-")));
  }
}

TEST(KeystoreTest, OpensslReadsItAsRos2sToolsDo) {
  ScratchDir scratch;
  const fs::path keystore = scratch / "keystore";
  CreateKeystore(keystore, {});
  const fs::path enclave = CreateEnclave(keystore, "/robot/tracker", PoseWriter());
  const std::string ca = (keystore / "public/ca.cert.pem").string();
  auto run = RunCommand("openssl verify -CAfile " + ca + " " + (enclave / "cert.pem").string());
  EXPECT_EQ(run.exit_code, 0) << run.output;
  run = RunCommand("openssl x509 -noout -subject -in " + (enclave / "cert.pem").string());
  EXPECT_THAT(run.output, HasSubstr("CN = /robot/tracker"));
  run = RunCommand("openssl pkey -noout -text -in " + (enclave / "key.pem").string());
  EXPECT_THAT(run.output, HasSubstr("prime256v1"));
  for (const char* document : {"permissions", "governance"}) {
    const fs::path p7s = enclave / (std::string(document) + ".p7s");
    run = RunCommand("openssl smime -verify -text -in " + p7s.string() + " -CAfile " + ca +
                     " -out " + (scratch / document).string());
    EXPECT_EQ(run.exit_code, 0) << document << ": " << run.output;
  }
  std::string permissions = sextant::testing::ReadFile(scratch / "permissions");
  std::erase(permissions, '\r');  // S/MIME's canonical text has CRLF line ends
  EXPECT_EQ(permissions, sextant::testing::ReadFile(enclave / "permissions.xml"));
  EXPECT_THAT(permissions, HasSubstr("<subject_name>CN=/robot/tracker</subject_name>"));
  EXPECT_THAT(permissions, HasSubstr("<id>7</id>"));
  EXPECT_THAT(permissions, HasSubstr("<publish>\n          <topics>\n            "
                                     "<topic>rt/sextant/pose</topic>"));
  EXPECT_THAT(permissions, HasSubstr("<subscribe>\n          <topics>\n            "
                                     "<topic>rt/initialpose</topic>"));
  EXPECT_THAT(permissions, HasSubstr("<default>DENY</default>"));
}

TEST(KeystoreTest, WorksInAKeystoreMadeAsSros2MakesThem) {
  ScratchDir scratch;
  const fs::path keystore = scratch / "ros";
  const auto made = RunCommand(std::string(SEXTANT_SROS2_KEYSTORE_SCRIPT) + " " +
                               keystore.string() + " /talker 0 rt/chatter");
  ASSERT_EQ(made.exit_code, 0) << made.output;
  // Theirs passes Sextant's checks, and Sextant adds its own enclave beside it.
  EXPECT_NO_THROW(CheckEnclave(EnclaveFilesIn(keystore / "enclaves/talker")));
  const fs::path ours = CreateEnclave(keystore, "/sextant/sextantd", PoseWriter());
  EXPECT_NO_THROW(CheckEnclave(EnclaveFilesIn(ours)));
  const auto verified =
      RunCommand("openssl verify -CAfile " + (keystore / "public/ca.cert.pem").string() + " " +
                 (ours / "cert.pem").string());
  EXPECT_EQ(verified.exit_code, 0) << verified.output;
}

TEST(KeystoreTest, RefusesAFolderInUseAndLeavesItAsItWas) {
  ScratchDir scratch;
  const fs::path used = scratch / "used";
  fs::create_directories(used);
  sextant::testing::WriteText(used / "notes.txt", "mine");
  EXPECT_THAT(InputErrorOf([&] { CreateKeystore(used, {}); }),
              HasSubstr("exists and is not an empty folder"));
  EXPECT_EQ(sextant::testing::ReadFile(used / "notes.txt"), "mine");
  EXPECT_EQ(std::distance(fs::directory_iterator(used), fs::directory_iterator()), 1);
  // An empty folder is taken.
  fs::create_directories(scratch / "empty");
  CreateKeystore(scratch / "empty", {});
  EXPECT_TRUE(fs::is_regular_file(scratch / "empty/public/ca.cert.pem"));
}

TEST(KeystoreTest, RefusesBadNamesAndAnEnclaveThatExists) {
  ScratchDir scratch;
  const fs::path keystore = scratch / "keystore";
  CreateKeystore(keystore, {});
  for (const char* name : {"sextant", "/", "/a//b", "/a b", "/a/", "/../x"}) {
    EXPECT_THAT(InputErrorOf([&] { CreateEnclave(keystore, name, PoseWriter()); }),
                HasSubstr("is not a ROS enclave name"))
        << name;
  }
  CreateEnclave(keystore, "/a", PoseWriter());
  const std::string before = sextant::testing::ReadFile(keystore / "enclaves/a/cert.pem");
  EXPECT_THAT(InputErrorOf([&] { CreateEnclave(keystore, "/a", PoseWriter()); }),
              HasSubstr("this enclave exists already"));
  EXPECT_EQ(sextant::testing::ReadFile(keystore / "enclaves/a/cert.pem"), before);
  EnclaveOptions bad = PoseWriter();
  bad.policy.publish.push_back("rt/<script>");
  EXPECT_THAT(InputErrorOf([&] { CreateEnclave(keystore, "/b", bad); }),
              HasSubstr("publish[2]: 'rt/<script>' is not a DDS topic name"));
  bad = PoseWriter();
  bad.policy.domains = {233};
  EXPECT_THAT(InputErrorOf([&] { CreateEnclave(keystore, "/b", bad); }),
              HasSubstr("domains: 233 is not 0..232"));
  EXPECT_FALSE(fs::exists(keystore / "enclaves/b"));
}

TEST(KeystoreTest, AnEnclaveOutsideAKeystoreNamesTheMissingFileAndWritesNothing) {
  ScratchDir scratch;
  const fs::path keystore = scratch / "keystore";
  CreateKeystore(keystore, {});
  fs::remove(keystore / "private/ca.key.pem");  // the links to it now dangle
  EXPECT_THAT(InputErrorOf([&] { CreateEnclave(keystore, "/x/y", PoseWriter()); }),
              HasSubstr("private/identity_ca.key.pem: missing: not a keystore"));
  EXPECT_FALSE(fs::exists(keystore / "enclaves/x"));
}

}  // namespace
}  // namespace sextant::security
