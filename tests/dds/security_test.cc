// DDS-Security with real participants on loopback (domains 200..204): a keystore made by
// lib/security, a secured publisher (sextantd's enclave) and readers and writers that are
// secured, unsecured, from another keystore, or without the permission they try to use. The
// capture of the wire is in tests/daemon/security_test.cc: in one process Fast DDS hands
// samples over without the network.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fmt/format.h>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <fstream>
#include <iostream>
#include <thread>

#include "dds_test_util.h"
#include "qos.h"  // lib/dds/src
#include "sextant/core/error.h"
#include "sextant/dds/publisher.h"
#include "sextant/dds/subscriber.h"
#include "sextant/dds/topics.h"
#include "sextant/security/enclave.h"
#include "sextant/security/keystore.h"
#include "sextant/testing/data.h"
#include "sextantPubSubTypes.h"

// Under ASan: full stacks for the allocations, so that the suppression of Fast DDS's PKI-DH leak
// on a failed handshake (tests/lsan.supp) sees its frames through libcrypto, which has no frame
// pointers. ASAN_OPTIONS from the environment still wins for what it sets.
extern "C" const char* __asan_default_options() { return "fast_unwind_on_malloc=0"; }

namespace sextant::dds {
namespace {

namespace fdds = eprosima::fastdds::dds;
namespace fs = std::filesystem;
using namespace std::chrono_literals;
using security::EnclaveFiles;
using testing::Inbox;

constexpr const char* kCamera = "cam";

security::EnclaveOptions Granting(const TopicAccess& access) {
  security::EnclaveOptions options;
  options.policy.domains = {200, 201, 202, 203, 204};
  options.policy.publish = access.publish;
  options.policy.subscribe = access.subscribe;
  return options;
}

std::unique_ptr<Publisher> Tracker(int domain, const std::optional<EnclaveFiles>& enclave) {
  PublisherOptions options;
  options.domain = domain;
  options.camera = kCamera;
  options.frame_id = "map";
  options.enclave = enclave;
  return Publisher::Create(options);
}

std::unique_ptr<Subscriber> Reader(int domain, Inbox* inbox,
                                   const std::optional<EnclaveFiles>& enclave) {
  SubscriberOptions options;
  options.domain = domain;
  options.camera = kCamera;
  options.enclave = enclave;
  return Subscriber::Create(options, inbox->PoseSink(), inbox->StatusSink());
}

// One keystore for the suite, as `sextant security` makes it, and a second one (the rogue's).
class SecurityTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scratch_ = new sextant::testing::ScratchDir();
    const fs::path keystore = *scratch_ / "keystore";
    security::CreateKeystore(keystore, {});
    const auto make = [&](const fs::path& store, const char* name, const TopicAccess& access) {
      return security::EnclaveFilesIn(security::CreateEnclave(store, name, Granting(access)));
    };
    tracker_ = new EnclaveFiles(make(keystore, "/sextant/sextantd", TrackerTopics({kCamera})));
    reader_ = new EnclaveFiles(make(keystore, "/sextant/echo", ReaderTopics({})));
    operator_ = new EnclaveFiles(make(keystore, "/operator", InitialPoseTopics()));
    const fs::path rogue_store = *scratch_ / "rogue";
    security::CreateKeystore(rogue_store, {});
    TopicAccess everything{{"*"}, {"*"}};
    rogue_ = new EnclaveFiles(make(rogue_store, "/sextant/sextantd", everything));
  }
  static void TearDownTestSuite() {
    delete tracker_;
    delete reader_;
    delete operator_;
    delete rogue_;
    delete scratch_;
  }

  static sextant::testing::ScratchDir* scratch_;
  static EnclaveFiles* tracker_;
  static EnclaveFiles* reader_;
  static EnclaveFiles* operator_;
  static EnclaveFiles* rogue_;
};
sextant::testing::ScratchDir* SecurityTest::scratch_ = nullptr;
EnclaveFiles* SecurityTest::tracker_ = nullptr;
EnclaveFiles* SecurityTest::reader_ = nullptr;
EnclaveFiles* SecurityTest::operator_ = nullptr;
EnclaveFiles* SecurityTest::rogue_ = nullptr;

// An rt/initialpose writer as RViz has one, on a participant of its own.
class InitialPoseWriter {
 public:
  InitialPoseWriter(int domain, const std::optional<EnclaveFiles>& enclave)
      : type_(new geometry_msgs::msg::dds_::PoseWithCovarianceStamped_PubSubType()) {
    fdds::DomainParticipantQos qos = internal::ParticipantQos(domain, {}, false, "operator");
    if (enclave) internal::AddSecurity(*enclave, &qos);
    participant_ = internal::CreateParticipant(domain, qos);
    type_.register_type(participant_);
    // The permissions are checked here: a topic the enclave may neither write nor read cannot
    // even be created.
    fdds::Topic* topic = participant_->create_topic(std::string(kInitialPoseTopic),
                                                    type_.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    fdds::Publisher* publisher = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    if (topic != nullptr && publisher != nullptr) {
      fdds::DataWriterQos writer_qos = fdds::DATAWRITER_QOS_DEFAULT;
      writer_qos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
      writer_ = publisher->create_datawriter(topic, writer_qos);
    }
  }
  ~InitialPoseWriter() { internal::DeleteParticipant(participant_); }
  bool created() const { return writer_ != nullptr; }
  int matched() const {
    fdds::PublicationMatchedStatus status;
    writer_->get_publication_matched_status(status);
    return status.current_count;
  }
  // Writes the camera at (x, y, z) in the map, looking along the map's axes.
  bool Write(double x) {
    geometry_msgs::msg::dds_::PoseWithCovarianceStamped_ msg;
    msg.header().frame_id("map");
    msg.pose().pose().position().x(x);
    msg.pose().pose().orientation().w(1.0);
    return writer_->write(&msg);
  }

 private:
  fdds::TypeSupport type_;
  fdds::DomainParticipant* participant_ = nullptr;
  fdds::DataWriter* writer_ = nullptr;
};

TEST_F(SecurityTest, ASecuredReaderReceivesThePosesAndTheStatus) {
  auto tracker = Tracker(200, *tracker_);
  Inbox inbox;
  auto reader = Reader(200, &inbox, *reader_);
  StatusSample status = testing::MakeStatus();
  ASSERT_TRUE(tracker->PublishStatus(status));
  const auto end = std::chrono::steady_clock::now() + 15s;
  for (std::uint64_t frame = 1; inbox.pose_count() < 10 && std::chrono::steady_clock::now() < end;
       ++frame) {
    tracker->PublishPose(testing::MakePose(frame));
    std::this_thread::sleep_for(10ms);
  }
  ASSERT_GE(inbox.pose_count(), 10u) << "the authenticated reader got no poses in 15 s";
  EXPECT_TRUE(inbox.WaitForStatuses(1, 5s));
  const ReceivedPose first = inbox.poses().front();
  EXPECT_EQ(first.pose.world_from_cam.translation,
            testing::MakePose(first.pose.frame).world_from_cam.translation);
}

// What an outsider gets from a secured tracker, beside an authenticated reader and operator
// that show the tracker was publishing and listening all along.
struct OutsiderCounts {
  std::size_t poses_seen = 0;
  int initial_poses_applied = 0;
  std::size_t insider_poses = 0;
  bool insider_initial_pose = false;
};

OutsiderCounts RunOutsider(int domain, const std::optional<EnclaveFiles>& outsider,
                           Publisher& tracker, const EnclaveFiles& reader,
                           const EnclaveFiles& operator_enclave) {
  OutsiderCounts counts;
  Inbox outsider_inbox, insider_inbox;
  SubscriberOptions options;
  options.domain = domain;
  options.camera = kCamera;
  options.enclave = outsider;
  auto outsider_reader = Subscriber::Create(options, outsider_inbox.PoseSink());
  InitialPoseWriter outsider_writer(domain, outsider);
  options.enclave = reader;
  auto insider_reader = Subscriber::Create(options, insider_inbox.PoseSink());
  // 5 s of poses and of the outsider's initial poses at 100 Hz: authentication takes about a
  // second here, so a leak would show many times over.
  std::atomic<bool> stop{false};
  std::thread flood([&] {
    while (!stop) {
      if (outsider_writer.created()) outsider_writer.Write(99.0);
      std::this_thread::sleep_for(10ms);
    }
  });
  const auto end = std::chrono::steady_clock::now() + 5s;
  InitialPose taken;
  for (std::uint64_t frame = 1; std::chrono::steady_clock::now() < end; ++frame) {
    tracker.PublishPose(testing::MakePose(frame));
    while (tracker.TakeInitialPose(&taken)) ++counts.initial_poses_applied;
    std::this_thread::sleep_for(10ms);
  }
  stop = true;
  flood.join();
  counts.poses_seen = outsider_inbox.pose_count();
  counts.insider_poses = insider_inbox.pose_count();
  // The control: an operator of the keystore moves the tracker.
  InitialPoseWriter insider_writer(domain, operator_enclave);
  if (insider_writer.created()) {
    counts.insider_initial_pose = testing::WaitFor(
        [&] {
          insider_writer.Write(1.5);
          return tracker.TakeInitialPose(&taken) && taken.world_from_cam.translation.x() == 1.5;
        },
        15s);
  }
  return counts;
}

TEST_F(SecurityTest, AnUnsecuredParticipantSeesNoPoseAndMovesNothing) {
  auto tracker = Tracker(201, *tracker_);
  const OutsiderCounts counts = RunOutsider(201, std::nullopt, *tracker, *reader_, *operator_);
  EXPECT_EQ(counts.poses_seen, 0u);
  EXPECT_EQ(counts.initial_poses_applied, 0);
  EXPECT_GT(counts.insider_poses, 100u) << "the control reader should have received poses";
  EXPECT_TRUE(counts.insider_initial_pose) << "the operator's initial pose should arrive";
  std::printf(
      "unsecured participant: poses seen %zu, initial poses applied %d (insider: %zu "
      "poses)\n",
      counts.poses_seen, counts.initial_poses_applied, counts.insider_poses);
}

TEST_F(SecurityTest, AParticipantOfAnotherKeystoreIsNotAuthenticated) {
  auto tracker = Tracker(202, *tracker_);
  const OutsiderCounts counts = RunOutsider(202, *rogue_, *tracker, *reader_, *operator_);
  EXPECT_EQ(counts.poses_seen, 0u);
  EXPECT_EQ(counts.initial_poses_applied, 0);
  EXPECT_GT(counts.insider_poses, 100u);
  EXPECT_TRUE(counts.insider_initial_pose);
  std::printf("another keystore's participant: poses seen %zu, initial poses applied %d\n",
              counts.poses_seen, counts.initial_poses_applied);
}

TEST_F(SecurityTest, PermissionsWithoutInitialPoseRefuseItsWriter) {
  auto tracker = Tracker(203, *tracker_);
  // The readers' enclave may read every camera's topics but write none.
  InitialPoseWriter reader_writer(203, *reader_);
  EXPECT_FALSE(reader_writer.created());
  InitialPoseWriter allowed(203, *operator_);
  ASSERT_TRUE(allowed.created());
  EXPECT_TRUE(testing::WaitFor([&] { return allowed.matched() == 1; }, 15s));
  // And the operator's enclave may not read the poses: its reader is refused when created.
  SubscriberOptions options;
  options.domain = 203;
  options.camera = kCamera;
  options.enclave = *operator_;
  Inbox inbox;
  EXPECT_THROW(Subscriber::Create(options, inbox.PoseSink()), sextant::IoError);
}

// Cyclone's configuration of an enclave: its builtin plugins (Debian ships them beside libddsc)
// with the enclave's files, as ROS 2's rmw_cyclonedds sets them.
std::string CycloneSecurityConfig(const EnclaveFiles& enclave, const fs::path& out) {
  const auto file = [](const fs::path& path) { return "file:" + path.string(); };
  const auto library = [](const char* name, const char* kind) {
    return fmt::format(
        "<Library path=\"{}/libdds_security_{}.so\" initFunction=\"init_{}\" "
        "finalizeFunction=\"finalize_{}\"/>",
        CYCLONE_SECURITY_PLUGINS, name, kind, kind);
  };
  std::ofstream(out) << fmt::format(
      "<CycloneDDS xmlns=\"https://cdds.io/config\"><Domain Id=\"any\"><Security>"
      "<Authentication>{}<IdentityCA>{}</IdentityCA><IdentityCertificate>{}"
      "</IdentityCertificate><PrivateKey>{}</PrivateKey></Authentication>"
      "<AccessControl>{}<PermissionsCA>{}</PermissionsCA><Governance>{}</Governance>"
      "<Permissions>{}</Permissions></AccessControl>"
      "<Cryptographic>{}</Cryptographic></Security></Domain></CycloneDDS>\n",
      library("auth", "authentication"), file(enclave.identity_ca), file(enclave.certificate),
      file(enclave.private_key), library("ac", "access_control"), file(enclave.permissions_ca),
      file(enclave.governance), file(enclave.permissions), library("crypto", "crypto"));
  return "CYCLONEDDS_URI=file://" + testing::ConfigFile("cyclone-loopback.xml").string() +
         ",file://" + out.string();
}

// Poses published to a secured Cyclone listener (a fresh participant) until it has `count` or
// its 30 s run out; the poses it printed (fewer than `count` if it did not exit cleanly).
int SecuredCyclonePosesReceived(const std::string& uri, Publisher& tracker, int count,
                                std::string* stderr_text) {
  testing::Child listener(
      {CYCLONE_ROS_PEER, "204", "pose", "rt/cam/pose", std::to_string(count), "30", "reliable"},
      {uri});
  std::string line;
  if (!listener.ReadLine(&line, 10s) || line != "ready") {
    *stderr_text = "the secured Cyclone listener did not start: " + listener.ReadAllStderr();
    return 0;
  }
  std::atomic<int> lines{0};
  std::thread reader([&] {
    std::string text;
    while (lines < count && listener.ReadLine(&text, 30s)) ++lines;
  });
  const auto end = std::chrono::steady_clock::now() + 30s;
  for (std::uint64_t frame = 1; lines < count && std::chrono::steady_clock::now() < end; ++frame) {
    tracker.PublishPose(testing::MakePose(frame));
    std::this_thread::sleep_for(10ms);
  }
  reader.join();
  const int exit_code = listener.Wait(10s);
  *stderr_text =
      fmt::format("the listener exited with {}: {}", exit_code, listener.ReadAllStderr());
  return exit_code == 0 ? lines.load() : std::min(lines.load(), count - 1);
}

TEST_F(SecurityTest, ASecuredCycloneReaderGetsTheSecuredPoses) {
  constexpr int kCount = 10;
  const std::string uri = CycloneSecurityConfig(*reader_, *scratch_ / "cyclone-security.xml");
  auto tracker = Tracker(204, *tracker_);
  std::string stderr_text;
  int received = SecuredCyclonePosesReceived(uri, *tracker, kCount, &stderr_text);
  // Debian's Cyclone 0.10 and Fast DDS 2.9 can stall a first PKI-DH handshake between them for
  // good: a CI run saw nothing in 30 s under qemu, where the whole test takes 8-11 s under qemu
  // even with four copies at once. A fresh participant is what a user would start; it must then
  // get every pose. A reader that got some poses but not all is not retried.
  if (received == 0) {
    std::cerr << "the first secured Cyclone listener got no pose in 30 s; a fresh one tries once "
                 "more ("
              << stderr_text << ")\n";
    received = SecuredCyclonePosesReceived(uri, *tracker, kCount, &stderr_text);
  }
  EXPECT_EQ(received, kCount) << stderr_text;
  std::string line;
  // The same Cyclone reader unsecured gets none of them in 5 s of poses.
  testing::Child outsider(
      {CYCLONE_ROS_PEER, "204", "pose", "rt/cam/pose", "1", "5", "reliable"},
      {"CYCLONEDDS_URI=file://" + testing::ConfigFile("cyclone-loopback.xml").string()});
  ASSERT_TRUE(outsider.ReadLine(&line, 10s));
  const auto outsider_end = std::chrono::steady_clock::now() + 6s;
  for (std::uint64_t frame = 1; std::chrono::steady_clock::now() < outsider_end; ++frame) {
    tracker->PublishPose(testing::MakePose(frame));
    std::this_thread::sleep_for(10ms);
  }
  EXPECT_EQ(outsider.Wait(10s), 1) << "an unsecured Cyclone reader got a pose";
}

}  // namespace
}  // namespace sextant::dds
