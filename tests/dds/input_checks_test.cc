// Every sample Sextant reads from the network is checked: a raw Fast DDS writer sends each kind
// of bad rt/initialpose and odometry (odom -> base on rt/tf); the publisher refuses it, counts it
// under its reason and hands nothing on, while a good sample still goes through (so that the
// tests can fail). Domains 210..212.
#include <gtest/gtest.h>
#include <spdlog/sinks/ringbuffer_sink.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <ctime>
#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/core/status/SubscriptionMatchedStatus.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <functional>
#include <limits>
#include <optional>
#include <thread>

#include "convert.h"  // lib/dds/src: the stamps as the publisher writes them
#include "dds_test_util.h"
#include "qos.h"  // lib/dds/src
#include "sextant/core/clock.h"
#include "sextant/core/error.h"
#include "sextant/dds/publisher.h"
#include "sextant/dds/topics.h"
#include "sextantPubSubTypes.h"

namespace sextant::dds {
namespace {

using namespace std::chrono_literals;
namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;
using InitialPoseMsg = geometry_msgs::msg::dds_::PoseWithCovarianceStamped_;
using TfMsg = tf2_msgs::msg::dds_::TFMessage_;

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// A raw participant with one reliable writer of `topic`, the way another node would send.
class RawWriter {
 public:
  RawWriter(int domain, fdds::TopicDataType* type, const std::string& topic) : type_(type) {
    participant_ = internal::CreateParticipant(
        domain, internal::ParticipantQos(domain, {}, false, "input_checks_test"));
    type_.register_type(participant_);
    fdds::Topic* t =
        participant_->create_topic(topic, type_.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    fdds::Publisher* publisher = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    fdds::DataWriterQos qos = fdds::DATAWRITER_QOS_DEFAULT;
    qos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
    qos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
    qos.history().depth = 16;
    writer_ = publisher->create_datawriter(t, qos);
  }
  ~RawWriter() { internal::DeleteParticipant(participant_); }
  RawWriter(const RawWriter&) = delete;
  RawWriter& operator=(const RawWriter&) = delete;

  bool WaitForReader() {
    return testing::WaitFor(
        [&] {
          fdds::PublicationMatchedStatus status;
          writer_->get_publication_matched_status(status);
          return status.current_count > 0;
        },
        10s);
  }
  bool Write(void* sample) { return writer_ != nullptr && writer_->write(sample); }

 private:
  fdds::TypeSupport type_;
  fdds::DomainParticipant* participant_ = nullptr;
  fdds::DataWriter* writer_ = nullptr;
};

// A good initial pose: in "map", at (0.5, 0, 0), stamped now, RViz's covariance.
InitialPoseMsg GoodInitialPose() {
  InitialPoseMsg m;
  m.header().frame_id("map");
  internal::ToWire(RealtimeNs(), &m.header().stamp());
  m.pose().pose().position().x(0.5);
  m.pose().pose().orientation().w(1.0);
  auto& c = m.pose().covariance();
  c.fill(0);
  c[0] = c[7] = 0.25;
  c[35] = 0.068;
  return m;
}

// A publisher reading rt/initialpose on `domain`, the map in the box (-1, -1, -1)..(1, 1, 1)
// and a writer matched with it; refusals logged into a ring buffer.
class InitialPoseTest : public ::testing::Test {
 protected:
  void Start(int domain, double min_interval_s) {
    previous_ = spdlog::default_logger();
    spdlog::set_default_logger(std::make_shared<spdlog::logger>("input_checks_test", sink_));
    PublisherOptions options;
    options.domain = domain;
    options.camera = "inputs";
    options.publish_map_points = false;
    options.inputs.initial_pose_min_interval_s = min_interval_s;
    publisher_ = Publisher::Create(options);
    publisher_->SetMapBounds(Eigen::Vector3d::Constant(-1), Eigen::Vector3d::Constant(1));
    writer_ = std::make_unique<RawWriter>(
        domain, new geometry_msgs::msg::dds_::PoseWithCovarianceStamped_PubSubType(),
        std::string(kInitialPoseTopic));
    ASSERT_TRUE(writer_->WaitForReader());
  }
  void TearDown() override {
    writer_.reset();
    publisher_.reset();
    if (previous_ != nullptr) spdlog::set_default_logger(previous_);
  }

  std::uint64_t Seen() const {
    const InputCounters c = publisher_->input_counters();
    return c.initial_pose_accepted + c.initial_pose_refused();
  }
  // Sends `m` and waits until the publisher has judged it.
  void SendAndWait(InitialPoseMsg m) {
    const std::uint64_t before = Seen();
    ASSERT_TRUE(writer_->Write(&m));
    ASSERT_TRUE(testing::WaitFor([&] { return Seen() > before; }, 5s)) << "never judged";
  }
  int RefusalLines() const {
    int n = 0;
    for (const std::string& line : sink_->last_formatted()) {
      n += line.find("refused") != std::string::npos ? 1 : 0;
    }
    return n;
  }

  std::shared_ptr<spdlog::sinks::ringbuffer_sink_mt> sink_ =
      std::make_shared<spdlog::sinks::ringbuffer_sink_mt>(256);
  std::shared_ptr<spdlog::logger> previous_;
  std::unique_ptr<Publisher> publisher_;
  std::unique_ptr<RawWriter> writer_;
};

struct BadInitialPose {
  const char* what;
  std::function<void(InitialPoseMsg*)> spoil;
  std::uint64_t InputCounters::*counter;
};

TEST_F(InitialPoseTest, EveryBadKindIsRefusedAndCountedAndAGoodOneAccepted) {
  Start(210, 0.0);
  const std::vector<BadInitialPose> bad = {
      {"NaN position", [](InitialPoseMsg* m) { m->pose().pose().position().y(kNan); },
       &InputCounters::initial_pose_not_finite},
      {"inf orientation", [](InitialPoseMsg* m) { m->pose().pose().orientation().z(kInf); },
       &InputCounters::initial_pose_not_finite},
      {"NaN covariance", [](InitialPoseMsg* m) { m->pose().covariance()[14] = kNan; },
       &InputCounters::initial_pose_not_finite},
      {"quaternion of norm 1.1", [](InitialPoseMsg* m) { m->pose().pose().orientation().w(1.1); },
       &InputCounters::initial_pose_bad_quaternion},
      {"zero quaternion", [](InitialPoseMsg* m) { m->pose().pose().orientation().w(0); },
       &InputCounters::initial_pose_bad_quaternion},
      {"negative variance", [](InitialPoseMsg* m) { m->pose().covariance()[7] = -0.1; },
       &InputCounters::initial_pose_bad_covariance},
      {"asymmetric covariance", [](InitialPoseMsg* m) { m->pose().covariance()[1] = 0.1; },
       &InputCounters::initial_pose_bad_covariance},
      {"covariance not PSD",
       [](InitialPoseMsg* m) { m->pose().covariance()[1] = m->pose().covariance()[6] = 1.0; },
       &InputCounters::initial_pose_bad_covariance},
      {"frame odom", [](InitialPoseMsg* m) { m->header().frame_id("odom"); },
       &InputCounters::initial_pose_wrong_frame},
      {"100 m outside the map", [](InitialPoseMsg* m) { m->pose().pose().position().x(100); },
       &InputCounters::initial_pose_outside_map},
      {"stamped 10 s ahead",
       [](InitialPoseMsg* m) {
         internal::ToWire(RealtimeNs() + 10'000'000'000, &m->header().stamp());
       },
       &InputCounters::initial_pose_future_stamp},
  };
  InitialPose taken;
  for (const BadInitialPose& b : bad) {
    SCOPED_TRACE(b.what);
    const std::uint64_t before = publisher_->input_counters().*(b.counter);
    InitialPoseMsg m = GoodInitialPose();
    b.spoil(&m);
    SendAndWait(m);
    EXPECT_EQ(publisher_->input_counters().*(b.counter), before + 1);
    EXPECT_FALSE(publisher_->TakeInitialPose(&taken));
  }
  const InputCounters refused = publisher_->input_counters();
  EXPECT_EQ(refused.initial_pose_accepted, 0u);
  EXPECT_EQ(refused.initial_pose_refused(), bad.size());

  // Inside the margin (5 m by default), a stamp of zero and a slightly long quaternion pass.
  InitialPoseMsg good = GoodInitialPose();
  good.pose().pose().position().x(5.5);
  internal::ToWire(0, &good.header().stamp());
  good.pose().pose().orientation().w(1.005);
  SendAndWait(good);
  EXPECT_EQ(publisher_->input_counters().initial_pose_accepted, 1u);
  ASSERT_TRUE(publisher_->TakeInitialPose(&taken));
  EXPECT_NEAR(taken.world_from_cam.translation.x(), 5.5, 1e-12);
  EXPECT_NEAR(taken.world_from_cam.rotation.norm(), 1.0, 1e-12);
  EXPECT_LE(RefusalLines(), static_cast<int>(bad.size()));
}

TEST_F(InitialPoseTest, AFloodIsLoggedInAFewLinesAndValidOnesAreRateLimited) {
  Start(211, 10.0);
  SendAndWait(GoodInitialPose());
  InitialPose taken;
  ASSERT_TRUE(publisher_->TakeInitialPose(&taken));
  // 300 valid poses right after: none may move the tracker again within 10 s.
  for (int i = 0; i < 300; ++i) {
    InitialPoseMsg m = GoodInitialPose();
    m.pose().pose().position().y(0.001 * i);
    ASSERT_TRUE(writer_->Write(&m));
  }
  // And 300 bad ones.
  for (int i = 0; i < 300; ++i) {
    InitialPoseMsg m = GoodInitialPose();
    m.pose().pose().position().x(kNan);
    ASSERT_TRUE(writer_->Write(&m));
  }
  EXPECT_TRUE(testing::WaitFor(
      [&] { return publisher_->input_counters().initial_pose_not_finite > 0; }, 5s));
  std::this_thread::sleep_for(200ms);
  const InputCounters c = publisher_->input_counters();
  EXPECT_EQ(c.initial_pose_accepted, 1u);
  EXPECT_GT(c.initial_pose_too_soon, 0u);
  EXPECT_FALSE(publisher_->TakeInitialPose(&taken));
  // The first refusal is logged, the rest wait for the next line 5 s later.
  EXPECT_EQ(RefusalLines(), 1) << "refused samples must not log one line each";
}

// A publisher reading odometry (odom -> base_link) and a writer of rt/tf.
class OdometryTest : public ::testing::Test {
 protected:
  void SetUp() override {
    PublisherOptions options;
    options.domain = 212;
    options.camera = "inputs";
    options.read_initial_pose = false;
    options.publish_map_points = false;
    options.tf.odom_frame = "odom";
    options.tf.base_frame = "base_link";
    publisher_ = Publisher::Create(options);
    writer_ = std::make_unique<RawWriter>(212, new tf2_msgs::msg::dds_::TFMessage_PubSubType(),
                                          std::string(kTfTopic));
    ASSERT_TRUE(writer_->WaitForReader());
  }

  std::uint64_t Seen() const {
    const InputCounters c = publisher_->input_counters();
    return c.odometry_accepted + c.odometry_refused();
  }
  // One odom -> base_link transform at `stamp_ns`, `x` forward, quaternion (0, 0, qz, qw).
  void SendAndWait(std::int64_t stamp_ns, double x, double qz = 0, double qw = 1,
                   const char* child = "base_link") {
    TfMsg m;
    m.transforms().resize(1);
    auto& t = m.transforms()[0];
    t.header().frame_id("odom");
    t.child_frame_id(child);
    internal::ToWire(stamp_ns, &t.header().stamp());
    t.transform().translation().x(x);
    t.transform().rotation().z(qz);
    t.transform().rotation().w(qw);
    const std::uint64_t before = Seen();
    ASSERT_TRUE(writer_->Write(&m));
    ASSERT_TRUE(testing::WaitFor([&] { return Seen() > before; }, 5s)) << "never judged";
  }

  std::unique_ptr<Publisher> publisher_;
  std::unique_ptr<RawWriter> writer_;
};

TEST_F(OdometryTest, EveryBadKindIsRefusedAndCountedAndGoodOnesUsed) {
  const std::int64_t t0 = RealtimeNs();
  SendAndWait(t0, 0.0);
  EXPECT_EQ(publisher_->input_counters().odometry_accepted, 1u);

  SendAndWait(t0 + 10'000'000'000, 0.0);
  EXPECT_EQ(publisher_->input_counters().odometry_future_stamp, 1u);
  SendAndWait(t0 - 60'000'000'000, 0.0);
  EXPECT_EQ(publisher_->input_counters().odometry_old_stamp, 1u);
  SendAndWait(t0 + 10'000'000, kNan);
  EXPECT_EQ(publisher_->input_counters().odometry_not_finite, 1u);
  SendAndWait(t0 + 10'000'000, 0.0, 0.0, 2.0);
  EXPECT_EQ(publisher_->input_counters().odometry_bad_quaternion, 1u);
  SendAndWait(t0 - 1'000'000'000, 0.0);
  EXPECT_EQ(publisher_->input_counters().odometry_out_of_order, 1u);
  // 10 m in 0.1 s (100 m/s), then a half turn in 0.1 s (31 rad/s).
  SendAndWait(t0 + 100'000'000, 10.0);
  EXPECT_EQ(publisher_->input_counters().odometry_jump, 1u);
  SendAndWait(t0 + 100'000'000, 0.0, 1.0, 0.0);
  EXPECT_EQ(publisher_->input_counters().odometry_jump, 2u);
  // Another frame's transform is not odometry: neither counted nor used.
  const std::uint64_t seen = Seen();
  TfMsg other;
  other.transforms().resize(1);
  other.transforms()[0].header().frame_id("odom");
  other.transforms()[0].child_frame_id("wheel");
  other.transforms()[0].transform().rotation().w(1.0);
  ASSERT_TRUE(writer_->Write(&other));

  // 0.1 m in 0.15 s is a robot's pace.
  SendAndWait(t0 + 150'000'000, 0.1);
  const InputCounters c = publisher_->input_counters();
  EXPECT_EQ(Seen(), seen + 1);
  EXPECT_EQ(c.odometry_accepted, 2u);
  EXPECT_EQ(c.odometry_refused(), 7u);
  EXPECT_EQ(publisher_->odometry_received(), 2u) << "only accepted odometry is used";

  // A frame at the jump's time: map -> odom comes from the odometry interpolated between 0 and
  // 0.1 m (2/3 of the way), not from the 10 m jump.
  fdds::DomainParticipant* participant = internal::CreateParticipant(
      212, internal::ParticipantQos(212, {}, false, "input_checks_tf_reader"));
  fdds::TypeSupport type(new tf2_msgs::msg::dds_::TFMessage_PubSubType());
  type.register_type(participant);
  fdds::Topic* topic = participant->create_topic(std::string(kTfTopic), type.get_type_name(),
                                                 fdds::TOPIC_QOS_DEFAULT);
  fdds::DataReader* reader = participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT)
                                 ->create_datareader(topic, internal::PoseReaderQos(true, 32));
  ASSERT_NE(reader, nullptr);
  ASSERT_TRUE(testing::WaitFor(
      [&] {
        fdds::SubscriptionMatchedStatus status;
        reader->get_subscription_matched_status(status);
        return status.current_count >= 2;  // the publisher's tf writer and the test's
      },
      10s));
  PoseSample pose;
  pose.stamp_ns = t0 + 100'000'000;
  pose.state = TrackingState::kTracking;
  std::optional<Eigen::Vector3d> map_to_odom;
  ASSERT_TRUE(testing::WaitFor(
      [&] {
        publisher_->PublishPose(pose);
        TfMsg m;
        fdds::SampleInfo info;
        while (reader->take_next_sample(&m, &info) == ReturnCode_t::RETCODE_OK) {
          for (const auto& t : m.transforms()) {
            if (info.valid_data && t.child_frame_id() == "odom") {
              const auto& v = t.transform().translation();
              map_to_odom = Eigen::Vector3d(v.x(), v.y(), v.z());
            }
          }
        }
        return map_to_odom.has_value();
      },
      10s));
  EXPECT_NEAR(map_to_odom->x(), -0.1 * 2.0 / 3.0, 1e-9);
  internal::DeleteParticipant(participant);
}

TEST(InputCheckOptionsTest, CheckNamesTheField) {
  InputCheckOptions o;
  EXPECT_NO_THROW(o.Check());
  o.max_odom_speed_mps = 0;
  try {
    o.Check();
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("dds.inputs.max_odom_speed_mps"), std::string::npos);
  }
  o = InputCheckOptions();
  o.max_future_s = kNan;
  EXPECT_THROW(o.Check(), InputError);
  PublisherOptions p;
  p.inputs.map_margin_m = -1;
  EXPECT_THROW(p.Check(), InputError);
}

}  // namespace
}  // namespace sextant::dds
