// Discovery Server mode with real processes on loopback (domains 218..221): Debian's
// fast-discovery-server, sextantd on the scene's replay and `sextant echo`, both CLIENTs of it
// with multicast discovery off; and the controls that show the test can fail.
#include <sys/socket.h>

#include <cstdlib>
#include <sstream>

#include "daemon_fixture.h"
#include "sextant/testing/loopback.h"

namespace sextant {
namespace {

constexpr const char* kServerBinary = "/usr/bin/fast-discovery-server";  // Debian's fastdds-tools
// What the controls' echo processes get to receive a pose that must not come; the echoes that
// must receive theirs get longer (they exit as soon as they have them): under ASan sextantd's
// poses reached them at 0.7 Hz.
constexpr int kEchoTimeoutS = 10;
constexpr int kReceiveTimeoutS = 90;

// argv run through setpriv (util-linux), which execs it (same pid) with SIGKILL as its
// parent-death signal: it dies with the test even when the test itself is killed (a CTest
// timeout), instead of holding its ports.
std::vector<std::string> DiesWithTheTest(std::vector<std::string> argv) {
  argv.insert(argv.begin(), {"/usr/bin/setpriv", "--pdeathsig", "KILL"});
  return argv;
}

class DiscoveryServerTest : public DaemonTest {
 protected:
  void SetUp() override {
    DaemonTest::SetUp();
    unsetenv("ROS_DISCOVERY_SERVER");
    unsetenv("ROS_SUPER_CLIENT");
    ASSERT_TRUE(std::filesystem::exists(kServerBinary))
        << kServerBinary << " is missing: install fastdds-tools (scripts/packages.txt)";
  }

  // Starts server 0 on 127.0.0.1:port and waits until it says it runs. testing::Process kills it
  // (SIGKILL) when the test ends, and DiesWithTheTest when the test process is killed.
  void StartServer(int port) {
    server_ = std::make_unique<testing::Process>(
        DiesWithTheTest({kServerBinary, "-i", "0", "-l", "127.0.0.1", "-p", std::to_string(port)}),
        scratch_.path() / "server.log");
    ASSERT_TRUE(server_->started());
    ASSERT_TRUE(
        WaitFor([&] { return server_->Log().find("Server is running") != std::string::npos; }, 10s))
        << server_->Log();
  }

  // sextantd on the built-in loopback settings (no profiles file), a client of `server`.
  std::unique_ptr<testing::Process> StartDaemon(int domain, const std::string& server) {
    const std::filesystem::path config = scratch_.path() / "discovery.yaml";
    std::ofstream(config) << "camera_name: cam\nmap: " << map_.string() << "\n"
                          << ReplaySource(scene_ / "desk/video/rgb.txt", true)
                          << "pipeline:\n  stop_timeout_ms: 30000\n"
                          << "dds:\n  domain: " << domain << "\n  discovery_server: \"" << server
                          << "\"\n  wait_for_readers: 1\n  wait_for_readers_s: 60\n";
    auto daemon = std::make_unique<testing::Process>(
        DiesWithTheTest({binary_.string(), "--config", config.string()}),
        scratch_.path() / "sextantd.log");
    EXPECT_TRUE(daemon->started());
    return daemon;
  }

  // `sextant echo` with `args` after its own; its JSON lines and errors go to `log`.
  std::unique_ptr<testing::Process> Echo(int domain, const std::vector<std::string>& args,
                                         const std::string& log, int timeout_s = kEchoTimeoutS) {
    std::vector<std::string> argv = {(testing::BinaryDir() / "tools/sextant").string(),
                                     "echo",
                                     "--domain",
                                     std::to_string(domain),
                                     "--format",
                                     "jsonl",
                                     "--timeout",
                                     std::to_string(timeout_s)};
    argv.insert(argv.end(), args.begin(), args.end());
    auto echo = std::make_unique<testing::Process>(DiesWithTheTest(argv), scratch_.path() / log);
    EXPECT_TRUE(echo->started());
    return echo;
  }

  // The lines of `log` that carry a pose of `camera`.
  static int PoseLines(const std::string& log, const std::string& camera) {
    std::istringstream lines(log);
    int count = 0;
    for (std::string line; std::getline(lines, line);) {
      if (line.find("\"camera\":\"" + camera + "\"") != std::string::npos) ++count;
    }
    return count;
  }

  std::unique_ptr<testing::Process> server_;
};

TEST_F(DiscoveryServerTest, SextantdAndEchoFindEachOtherThroughTheServer) {
  constexpr int kDomain = 218;
  const std::string server = "127.0.0.1:" + std::to_string(testing::FreeLoopbackPort(SOCK_DGRAM));
  StartServer(std::stoi(server.substr(server.find(':') + 1)));
  // A reader with multicast (simple) discovery on the same domain: it must hear nothing of a
  // daemon that discovers through the server only.
  dds::SubscriberOptions simple;
  simple.domain = kDomain;
  simple.camera = "cam";
  std::atomic<int> simple_poses{0};
  auto simple_reader =
      dds::Subscriber::Create(simple, [&](const dds::ReceivedPose&) { ++simple_poses; });

  auto daemon = StartDaemon(kDomain, server);
  // Every camera (a SUPER_CLIENT), by --discovery-server.
  auto all = Echo(kDomain, {"--discovery-server", server, "--camera", "all", "--count", "10"},
                  "echo_all.jsonl", kReceiveTimeoutS);
  // One camera (a CLIENT), by ROS_DISCOVERY_SERVER as ROS 2 nodes get it.
  setenv("ROS_DISCOVERY_SERVER", server.c_str(), 1);
  auto one = Echo(kDomain, {"--camera", "cam", "--count", "5"}, "echo_env.jsonl", kReceiveTimeoutS);
  unsetenv("ROS_DISCOVERY_SERVER");

  const std::optional<int> all_code = all->Wait(std::chrono::seconds(kReceiveTimeoutS + 10));
  const std::optional<int> one_code = one->Wait(std::chrono::seconds(kReceiveTimeoutS + 10));
  ASSERT_TRUE(all_code.has_value()) << all->Log();
  ASSERT_TRUE(one_code.has_value()) << one->Log();
  EXPECT_EQ(*all_code, 0) << all->Log() << daemon->Log();
  EXPECT_EQ(*one_code, 0) << one->Log() << daemon->Log();
  EXPECT_EQ(PoseLines(all->Log(), "cam"), 10) << all->Log();
  EXPECT_EQ(PoseLines(one->Log(), "cam"), 5) << one->Log();
  EXPECT_EQ(simple_poses.load(), 0) << "a multicast reader got poses of a server client";
  daemon->Signal(SIGTERM);
  const std::optional<int> code = daemon->Wait(10s);
  ASSERT_TRUE(code.has_value()) << daemon->Log();
  EXPECT_EQ(*code, 0) << daemon->Log();
}

// The control: the same daemon and echo, but echo is a client of a server that does not run.
TEST_F(DiscoveryServerTest, EchoPointedAtAServerThatIsNotRunningReceivesNone) {
  constexpr int kDomain = 219;
  const int port = testing::FreeLoopbackPort(SOCK_DGRAM);
  StartServer(port);
  auto daemon = StartDaemon(kDomain, "127.0.0.1:" + std::to_string(port));
  int other = testing::FreeLoopbackPort(SOCK_DGRAM);
  while (other == port) other = testing::FreeLoopbackPort(SOCK_DGRAM);
  auto echo = Echo(kDomain,
                   {"--discovery-server", "127.0.0.1:" + std::to_string(other), "--camera", "cam",
                    "--count", "1"},
                   "echo_none.jsonl");
  const std::optional<int> code = echo->Wait(std::chrono::seconds(kEchoTimeoutS + 10));
  ASSERT_TRUE(code.has_value()) << echo->Log();
  EXPECT_EQ(*code, 1) << echo->Log();
  EXPECT_EQ(PoseLines(echo->Log(), "cam"), 0) << echo->Log();
  EXPECT_NE(echo->Log().find("0 of 1 samples arrived within"), std::string::npos) << echo->Log();
  // And a multicast echo hears nothing of the daemon either.
  auto simple = Echo(kDomain, {"--camera", "cam", "--count", "1"}, "echo_simple.jsonl");
  const std::optional<int> simple_code = simple->Wait(std::chrono::seconds(kEchoTimeoutS + 10));
  ASSERT_TRUE(simple_code.has_value()) << simple->Log();
  EXPECT_EQ(*simple_code, 1) << simple->Log();
}

// Bad values stop both programs before they join the network, naming the option or variable.
TEST_F(DiscoveryServerTest, BadServersAreRefusedNamingTheOptionOrVariable) {
  const std::filesystem::path config = WriteConfig(220, "cam", false);
  testing::Process daemon({binary_.string(), "--config", config.string(), "--discovery-server",
                           "127.0.0.1:70000", "--check-config"},
                          scratch_.path() / "check.log");
  ASSERT_EQ(daemon.Wait(30s), std::optional<int>(1)) << daemon.Log();
  EXPECT_NE(daemon.Log().find("--discovery-server: server 0 '127.0.0.1:70000': port 70000"),
            std::string::npos)
      << daemon.Log();
  auto echo = Echo(220, {"--discovery-server", "no-such-host.invalid:11811"}, "bad_host.log");
  ASSERT_EQ(echo->Wait(30s), std::optional<int>(1)) << echo->Log();
  EXPECT_NE(echo->Log().find("discovery_server: cannot resolve host 'no-such-host.invalid'"),
            std::string::npos)
      << echo->Log();
  setenv("ROS_DISCOVERY_SERVER", "127.0.0.1:11811;localhost:x", 1);
  auto env = Echo(220, {}, "bad_env.log");
  unsetenv("ROS_DISCOVERY_SERVER");
  ASSERT_EQ(env->Wait(30s), std::optional<int>(1)) << env->Log();
  EXPECT_NE(env->Log().find("ROS_DISCOVERY_SERVER: server 1 'localhost:x'"), std::string::npos)
      << env->Log();
}

}  // namespace
}  // namespace sextant
