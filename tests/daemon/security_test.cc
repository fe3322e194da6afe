// sextantd and `sextant echo` with DDS-Security, set up as ROS 2 sets it up (the
// ROS_SECURITY_* variables), and the loopback traffic captured meanwhile. Domains 206..209.
#include <gmock/gmock.h>

#include <cstdlib>

#include "daemon_fixture.h"
#include "sextant/dds/topics.h"
#include "sextant/security/enclave.h"
#include "sextant/security/keystore.h"
#include "sextant/testing/loopback.h"

namespace sextant {
namespace {

using ::testing::HasSubstr;

constexpr const char* kCamera = "sec";
// Every pose's header.frame_id: a string no other packet holds, so that a pose in the clear
// shows in the capture.
constexpr const char* kMarkerFrame = "plaintextmarkerframe";
// The poses each echo that must get them waits for, and how long it may take: under ASan
// sextantd's poses reach an echo at about 1 Hz.
constexpr int kPoses = 10;
constexpr const char* kReceiveTimeoutS = "120";

class SecurityDaemonTest : public DaemonTest {
 protected:
  void SetUp() override {
    DaemonTest::SetUp();
    keystore_ = scratch_.path() / "keystore";
    security::CreateKeystore(keystore_, {});
    security::EnclaveOptions tracker;
    tracker.policy.domains = {206, 207, 208, 209};
    const dds::TopicAccess tracks = dds::TrackerTopics({kCamera});
    tracker.policy.publish = tracks.publish;
    tracker.policy.subscribe = tracks.subscribe;
    security::CreateEnclave(keystore_, "/sextant/sextantd", tracker);
    security::EnclaveOptions reader = tracker;
    const dds::TopicAccess reads = dds::ReaderTopics({});
    reader.policy.publish = reads.publish;
    reader.policy.subscribe = reads.subscribe;
    security::CreateEnclave(keystore_, "/sextant/echo", reader);
  }
  void TearDown() override { Secure(false); }

  // ROS 2's variables for this process and its children.
  void Secure(bool on, const std::string& override_enclave = "") {
    for (const char* name : {"ROS_SECURITY_ENABLE", "ROS_SECURITY_STRATEGY",
                             "ROS_SECURITY_KEYSTORE", "ROS_SECURITY_ENCLAVE_OVERRIDE"}) {
      unsetenv(name);
    }
    if (!on) return;
    setenv("ROS_SECURITY_ENABLE", "true", 1);
    setenv("ROS_SECURITY_STRATEGY", "Enforce", 1);
    setenv("ROS_SECURITY_KEYSTORE", keystore_.c_str(), 1);
    if (!override_enclave.empty()) {
      setenv("ROS_SECURITY_ENCLAVE_OVERRIDE", override_enclave.c_str(), 1);
    }
  }

  std::filesystem::path Config(int domain, const std::string& dds = "") {
    return WriteConfig(domain, kCamera, true,
                       std::string("tf:\n  map_frame: ") + kMarkerFrame + "\n", "", "", dds);
  }

  std::unique_ptr<testing::Process> Echo(int domain, const std::string& log,
                                         std::vector<std::string> extra = {},
                                         const std::string& timeout_s = kReceiveTimeoutS) {
    std::vector<std::string> args = {(testing::BinaryDir() / "tools/sextant").string(),
                                     "echo",
                                     "--domain",
                                     std::to_string(domain),
                                     "--camera",
                                     kCamera,
                                     "--format",
                                     "none",
                                     "--count",
                                     std::to_string(kPoses),
                                     "--timeout",
                                     timeout_s};
    args.insert(args.end(), extra.begin(), extra.end());
    return std::make_unique<testing::Process>(args, scratch_.path() / log);
  }

  // Runs sextantd and echo on `domain` under a capture of lo; the payloads holding the marker.
  std::size_t RunAndCapture(int domain, bool secured) {
    testing::PayloadLog log;
    testing::LoopbackCapture capture(domain, 0, log.Sink());
    EXPECT_TRUE(capture.open()) << "cannot capture on lo (AF_PACKET needs root or "
                                   "CAP_NET_RAW): "
                                << std::strerror(capture.error());
    Secure(secured);
    auto daemon = Start(Config(domain));
    auto echo = Echo(domain, "echo.log");
    const std::optional<int> code = echo->Wait(150s);
    Secure(false);
    daemon->Signal(SIGTERM);
    EXPECT_EQ(daemon->Wait(30s).value_or(-1), 0) << daemon->Log();
    capture.Stop();
    EXPECT_EQ(code.value_or(-1), 0) << "echo should get its poses:\n"
                                    << echo->Log() << daemon->Log();
    if (secured) {
      EXPECT_THAT(daemon->Log(), HasSubstr("security: DDS-Security on, enclave "));
    }
    EXPECT_GT(log.size(), static_cast<std::size_t>(kPoses));
    return log.CountHolding(kMarkerFrame);
  }

  std::filesystem::path keystore_;
};

TEST_F(SecurityDaemonTest, ASecuredEchoGetsThePosesAndTheWireCarriesNoneInTheClear) {
  const std::size_t plain = RunAndCapture(207, false);
  const std::size_t secured = RunAndCapture(206, true);
  std::printf("packets on lo holding the poses' frame_id: unsecured %zu, secured %zu\n", plain,
              secured);
  // The control: without security the capture sees every pose, so it can see them at all.
  EXPECT_GE(plain, kPoses / 2u);  // one per pose sample, unless several share a datagram
  EXPECT_EQ(secured, 0u);
}

TEST_F(SecurityDaemonTest, AnUnsecuredEchoGetsNothingFromASecuredTracker) {
  // sextantd as the secured service runs it: the enclave's six files flat in one folder
  // (systemd's credentials folder), named by dds.security.enclave with no keystore.
  const std::filesystem::path credentials = scratch_.path() / "credentials";
  std::filesystem::create_directories(credentials);
  for (const auto& entry :
       std::filesystem::directory_iterator(keystore_ / "enclaves/sextant/sextantd")) {
    if (entry.path().extension() == ".xml") continue;
    std::filesystem::copy_file(entry.path(), credentials / entry.path().filename());
    std::filesystem::permissions(credentials / entry.path().filename(),
                                 std::filesystem::perms::owner_read);
  }
  auto daemon = Start(Config(209, "  security:\n    enclave: " + credentials.string() + "\n"));
  Secure(true);  // the insider echo: ROS 2's variables
  auto insider = Echo(209, "insider.log");
  Secure(false);
  auto outsider = Echo(209, "outsider.log", {}, "15");
  EXPECT_EQ(insider->Wait(150s).value_or(-1), 0) << insider->Log() << daemon->Log();
  EXPECT_EQ(outsider->Wait(60s).value_or(-1), 1) << outsider->Log();
  EXPECT_THAT(outsider->Log(), HasSubstr("echo: 0 of 10 samples arrived within 15 s"));
  daemon->Signal(SIGTERM);
  EXPECT_EQ(daemon->Wait(30s).value_or(-1), 0) << daemon->Log();
}

TEST_F(SecurityDaemonTest, AMissingExpiredOrWrongEnclaveStopsBeforeJoiningTheNetwork) {
  testing::PayloadLog log;
  testing::LoopbackCapture capture(208, 0, log.Sink());
  ASSERT_TRUE(capture.open()) << std::strerror(capture.error());
  // Missing: another enclave's name, enforced.
  Secure(true, "/nobody");
  auto daemon = Start(Config(208));
  EXPECT_EQ(daemon->Wait(30s).value_or(-1), 1) << daemon->Log();
  EXPECT_THAT(daemon->Log(), HasSubstr("security: security is enforced, but " +
                                       (keystore_ / "enclaves/nobody").string()));
  // Expired.
  security::EnclaveOptions old;
  old.valid_from_days = -30;
  old.validity_days = 10;
  old.policy.domains = {208};
  security::CreateEnclave(keystore_, "/old", old);
  Secure(true, "/old");
  daemon = Start(Config(208));
  EXPECT_EQ(daemon->Wait(30s).value_or(-1), 1) << daemon->Log();
  EXPECT_THAT(daemon->Log(), HasSubstr("enclaves/old/cert.pem: the certificate expired on "));
  // Wrong: echo given sextantd's folder with echo's key.
  const std::filesystem::path mixed = scratch_.path() / "mixed";
  std::filesystem::create_directories(mixed);
  for (const auto& entry :
       std::filesystem::directory_iterator(keystore_ / "enclaves/sextant/sextantd")) {
    std::filesystem::copy_file(entry.path(), mixed / entry.path().filename());
  }
  std::filesystem::copy_file(keystore_ / "enclaves/sextant/echo/key.pem", mixed / "key.pem",
                             std::filesystem::copy_options::overwrite_existing);
  Secure(false);
  auto echo = Echo(208, "echo.log", {"--enclave", mixed.string()});
  EXPECT_EQ(echo->Wait(30s).value_or(-1), 1) << echo->Log();
  EXPECT_THAT(echo->Log(), HasSubstr("mixed/key.pem: does not match cert.pem"));
  capture.Stop();
  EXPECT_EQ(log.size(), 0u) << "a refused program sent packets on the domain";
}

}  // namespace
}  // namespace sextant
