#include "sextant/dds/publisher.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <map>
#include <mutex>

#include "convert.h"
#include "discovery_qos.h"
#include "input_checks.h"
#include "participant_impl.h"
#include "qos.h"
#include "sextant/core/error.h"
#include "sextant/core/latest_value.h"
#include "sextant/dds/topics.h"
#include "sextantPubSubTypes.h"
#include "transform_history.h"

namespace sextant::dds {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

namespace {

// tf2 frame ids: no leading '/', no spaces, bounded like the rest of Sextant's names.
void CheckFrameId(const std::string& frame, const char* field, bool may_be_empty) {
  if (frame.empty() && may_be_empty) return;
  if (frame.empty() || frame.size() > kMaxCameraNameLength || frame.front() == '/' ||
      frame.find_first_of(" \t\n") != std::string::npos) {
    throw InputError(
        fmt::format("{}: '{}' is not a tf2 frame id (1..{} characters, no leading '/', no spaces)",
                    field, frame, kMaxCameraNameLength));
  }
}

}  // namespace

std::string TfOptions::CameraFrame(const std::string& camera) const {
  if (role == Role::kRigBody) return base_frame;
  return camera_frame.empty() ? camera + "_optical_frame" : camera_frame;
}

void TfOptions::Check() const {
  CheckFrameId(camera_frame, "tf.camera_frame", true);
  CheckFrameId(odom_frame, "tf.odom_frame", true);
  CheckFrameId(base_frame, "tf.base_frame", true);
  if (!odom_frame.empty() && base_frame.empty()) {
    throw InputError(
        "tf.base_frame: needed with tf.odom_frame (map -> odom is composed from odom -> base)");
  }
  if (!odom_frame.empty() && odom_frame == base_frame) {
    throw InputError(fmt::format("tf.base_frame: '{}' is also the odom frame", base_frame));
  }
  if (role != Role::kCamera && base_frame.empty()) {
    throw InputError("tf.base_frame: a rig needs its body's frame (e.g. base_link)");
  }
  if (role == Role::kRigBody &&
      (base_from_camera.translation.norm() > 0 ||
       !base_from_camera.rotation.isApprox(Eigen::Quaterniond::Identity()))) {
    throw InputError("tf.camera_in_base: the rig's body is its base frame (the identity)");
  }
  if (std::abs(base_from_camera.rotation.norm() - 1.0) > 1e-6) {
    throw InputError(
        fmt::format("tf.camera_in_base: the rotation is not a unit quaternion (|q| = {})",
                    base_from_camera.rotation.norm()));
  }
  if (!(max_odom_age_s >= 0)) {
    throw InputError(fmt::format("tf.max_odom_age_s: {} is negative", max_odom_age_s));
  }
}

void PublisherOptions::Check() const {
  internal::CheckDomainAndProfiles(domain, profiles);
  tf.Check();
  inputs.Check();
  if (!IsValidCameraName(camera)) {
    throw InputError(fmt::format(
        "camera: '{}' is not a camera name ([A-Za-z][A-Za-z0-9_]*, at most {} characters, not "
        "'all')",
        camera, kMaxCameraNameLength));
  }
  if (frame_id.empty() || frame_id.size() > kMaxCameraNameLength) {
    throw InputError(
        fmt::format("frame_id: '{}' must have 1..{} characters", frame_id, kMaxCameraNameLength));
  }
  if (allow_lan && !profiles.empty()) {
    throw InputError(
        "allow_lan: applies only to the built-in settings; with a profiles file the file "
        "chooses the transports");
  }
  ChooseDiscovery(discovery_server, "discovery_server");  // servers on loopback: at Create
  const std::string camera_frame = tf.CameraFrame(camera);
  for (const auto& [frame, field] :
       {std::pair{camera_frame, "tf.camera_frame"}, std::pair{tf.odom_frame, "tf.odom_frame"},
        std::pair{tf.base_frame, "tf.base_frame"}}) {
    if (frame == frame_id) {
      throw InputError(fmt::format("{}: '{}' is the map frame too", field, frame));
    }
  }
  if (camera_frame == tf.odom_frame ||
      (camera_frame == tf.base_frame && tf.role != TfOptions::Role::kRigBody)) {
    throw InputError(
        fmt::format("tf.camera_frame: '{}' is also the odom or base frame", camera_frame));
  }
  if (deadline_ms < 0) {
    throw InputError(fmt::format("deadline_ms: {} is negative (0 means no deadline)", deadline_ms));
  }
}

namespace {

// Logs what readers cannot get from a writer; runs on Fast DDS's threads.
class WriterListener : public fdds::DataWriterListener {
 public:
  void on_offered_incompatible_qos(fdds::DataWriter* writer,
                                   const fdds::OfferedIncompatibleQosStatus& status) override {
    spdlog::warn(
        "DDS: a reader of '{}' requests QoS this writer does not offer: policy {} ({}), {} "
        "reader(s) so far",
        writer->get_topic()->get_name(), static_cast<std::uint32_t>(status.last_policy_id),
        internal::QosPolicyName(status.last_policy_id), status.total_count);
  }
  void on_publication_matched(fdds::DataWriter* writer,
                              const fdds::PublicationMatchedStatus& status) override {
    spdlog::debug("DDS: '{}' has {} matched reader(s)", writer->get_topic()->get_name(),
                  status.current_count);
  }
  void on_offered_deadline_missed(fdds::DataWriter* writer,
                                  const fdds::OfferedDeadlineMissedStatus& status) override {
    spdlog::debug("DDS: '{}' missed its offered deadline ({} times)",
                  writer->get_topic()->get_name(), status.total_count);
  }
};

// The inputs a localizer reads: rt/initialpose, and odometry on rt/tf (only with
// tf.odom_frame). Fast DDS may call on_data_available from several receive threads: the mutex
// keeps the sample buffers and the single writer of each LatestValue to one at a time.
class InputListener : public fdds::DataReaderListener {
 public:
  explicit InputListener(const PublisherOptions& options) : options_(options) {}

  void on_data_available(fdds::DataReader* reader) override {
    std::lock_guard lock(mutex_);
    try {
      fdds::SampleInfo info;
      if (reader->get_topicdescription()->get_name() == kInitialPoseTopic) {
        while (reader->take_next_sample(&initial_pose_msg_, &info) == ReturnCode_t::RETCODE_OK) {
          if (info.valid_data) OnInitialPose();
        }
      } else {
        while (reader->take_next_sample(&tf_msg_, &info) == ReturnCode_t::RETCODE_OK) {
          if (info.valid_data) OnTransforms();
        }
      }
    } catch (const std::exception& e) {  // never end Fast DDS's thread
      spdlog::error("DDS: reading '{}': {}", reader->get_topicdescription()->get_name(), e.what());
    }
  }

  void on_requested_incompatible_qos(fdds::DataReader* reader,
                                     const fdds::RequestedIncompatibleQosStatus& status) override {
    spdlog::warn(
        "DDS: a writer of '{}' does not offer the QoS this reader requests: policy {} ({})",
        reader->get_topicdescription()->get_name(),
        static_cast<std::uint32_t>(status.last_policy_id),
        internal::QosPolicyName(status.last_policy_id));
  }

  LatestValue<InitialPose>& initial_pose() { return initial_pose_; }
  LatestValue<internal::TransformHistory>& odometry() { return odometry_; }
  std::uint64_t odometry_received() const {
    return odometry_counts_.Get(internal::OdometryVerdict::kAccepted);
  }

  void SetMapBounds(const Eigen::Vector3d& min, const Eigen::Vector3d& max) {
    std::lock_guard lock(mutex_);
    initial_pose_check_.SetMapBounds(min, max);
  }

  InputCounters Counters() const {
    using P = internal::InitialPoseVerdict;
    using O = internal::OdometryVerdict;
    const auto& p = initial_pose_counts_;
    const auto& o = odometry_counts_;
    InputCounters c;
    c.initial_pose_accepted = p.Get(P::kAccepted);
    c.initial_pose_not_finite = p.Get(P::kNotFinite);
    c.initial_pose_bad_quaternion = p.Get(P::kBadQuaternion);
    c.initial_pose_bad_covariance = p.Get(P::kBadCovariance);
    c.initial_pose_wrong_frame = p.Get(P::kWrongFrame);
    c.initial_pose_outside_map = p.Get(P::kOutsideMap);
    c.initial_pose_future_stamp = p.Get(P::kFutureStamp);
    c.initial_pose_too_soon = p.Get(P::kTooSoon);
    c.odometry_accepted = o.Get(O::kAccepted);
    c.odometry_not_finite = o.Get(O::kNotFinite);
    c.odometry_bad_quaternion = o.Get(O::kBadQuaternion);
    c.odometry_future_stamp = o.Get(O::kFutureStamp);
    c.odometry_old_stamp = o.Get(O::kOldStamp);
    c.odometry_out_of_order = o.Get(O::kOutOfOrder);
    c.odometry_jump = o.Get(O::kJump);
    return c;
  }

 private:
  static std::int64_t ClockNs(clockid_t clock) {
    timespec now{};
    clock_gettime(clock, &now);
    return static_cast<std::int64_t>(now.tv_sec) * 1'000'000'000 + now.tv_nsec;
  }

  static internal::WirePose ToWirePose(const builtin_interfaces::msg::dds_::Time_& stamp, double x,
                                       double y, double z,
                                       const geometry_msgs::msg::dds_::Quaternion_& q) {
    internal::WirePose w;
    w.stamp_ns = internal::FromWire(stamp);
    w.position = {x, y, z};
    w.xyzw = {q.x(), q.y(), q.z(), q.w()};
    return w;
  }

  // At most one line per kRefusalLogPeriodNs, with how many were refused since the last one: a
  // flood costs counters, not a log line per sample. The first refusal is logged at once.
  void LogRefusal(const char* input, const char* reason, std::int64_t monotonic_now_ns) {
    ++refused_unlogged_;
    if (monotonic_now_ns < next_refusal_log_ns_) return;
    spdlog::warn(
        "DDS: refused {} input sample(s) since the last such line (latest: {}, {}); the "
        "diagnostics count them per reason",
        refused_unlogged_, input, reason);
    refused_unlogged_ = 0;
    next_refusal_log_ns_ = monotonic_now_ns + kRefusalLogPeriodNs;
  }

  void OnInitialPose() {
    using internal::InitialPoseVerdict;
    const std::int64_t monotonic_now = ClockNs(CLOCK_MONOTONIC);
    const auto& msg = initial_pose_msg_;
    InitialPoseVerdict verdict = InitialPoseVerdict::kWrongFrame;
    Rigid3 given;
    if (msg.header().frame_id() == options_.frame_id) {
      const auto& p = msg.pose().pose().position();
      verdict = initial_pose_check_.Check(
          ToWirePose(msg.header().stamp(), p.x(), p.y(), p.z(), msg.pose().pose().orientation()),
          internal::FromWire(msg.pose().covariance()), ClockNs(CLOCK_REALTIME), monotonic_now,
          &given);
    }
    initial_pose_counts_.Add(verdict);
    if (verdict != InitialPoseVerdict::kAccepted) {
      LogRefusal("initial pose", internal::VerdictName(verdict), monotonic_now);
      return;
    }
    InitialPose pose;
    pose.stamp_ns = internal::FromWire(msg.header().stamp());
    // RViz gives the robot's pose (its base) when there is one; the camera sits on it.
    pose.world_from_cam =
        options_.tf.base_frame.empty() ? given : given * options_.tf.base_from_camera;
    pose.world_from_cam.rotation.normalize();
    pose.covariance = internal::FromWire(msg.pose().covariance());
    const Eigen::Vector3d c = pose.world_from_cam.translation;
    // Accepted poses come at most once per initial_pose_min_interval_s: one line each.
    spdlog::info("DDS: initial pose received: camera at ({:.3f}, {:.3f}, {:.3f}) in '{}'", c.x(),
                 c.y(), c.z(), options_.frame_id);
    initial_pose_.Publish(pose);
  }

  void OnTransforms() {
    using internal::OdometryVerdict;
    bool added = false;
    for (const auto& t : tf_msg_.transforms()) {
      if (t.header().frame_id() != options_.tf.odom_frame ||
          t.child_frame_id() != options_.tf.base_frame) {
        continue;  // our own map -> odom, and everybody else's frames
      }
      const auto& v = t.transform().translation();
      Rigid3 odom_from_base;
      const OdometryVerdict verdict = odometry_check_.Check(
          ToWirePose(t.header().stamp(), v.x(), v.y(), v.z(), t.transform().rotation()),
          ClockNs(CLOCK_REALTIME), &odom_from_base);
      odometry_counts_.Add(verdict);
      if (verdict != OdometryVerdict::kAccepted) {
        LogRefusal("odometry", internal::VerdictName(verdict), ClockNs(CLOCK_MONOTONIC));
        continue;
      }
      history_.Add(internal::FromWire(t.header().stamp()), odom_from_base);
      added = true;
    }
    if (added) odometry_.Publish(history_);
  }

  static constexpr std::int64_t kRefusalLogPeriodNs = 5'000'000'000;
  const PublisherOptions& options_;
  std::mutex mutex_;
  geometry_msgs::msg::dds_::PoseWithCovarianceStamped_ initial_pose_msg_;
  tf2_msgs::msg::dds_::TFMessage_ tf_msg_;
  internal::TransformHistory history_;  // written here, copied out through odometry_
  LatestValue<InitialPose> initial_pose_;
  LatestValue<internal::TransformHistory> odometry_;
  internal::InitialPoseCheck initial_pose_check_{options_.inputs};
  internal::OdometryCheck odometry_check_{options_.inputs};
  internal::VerdictCounts<internal::InitialPoseVerdict> initial_pose_counts_;
  internal::VerdictCounts<internal::OdometryVerdict> odometry_counts_;
  std::uint64_t refused_unlogged_ = 0;
  std::int64_t next_refusal_log_ns_ = 0;  // monotonic
};

}  // namespace

struct Publisher::Impl {
  PublisherOptions options;
  std::string camera_frame;
  WriterListener listener;
  std::unique_ptr<InputListener> inputs;
  std::shared_ptr<Participant> shared;  // this camera's, or one that other cameras use too
  fdds::DomainParticipant* participant = nullptr;
  fdds::Publisher* publisher = nullptr;
  fdds::Subscriber* subscriber = nullptr;  // null without inputs
  fdds::DataWriter* pose_writer = nullptr;
  fdds::DataWriter* pose_cov_writer = nullptr;
  fdds::DataWriter* camera_pose_writer = nullptr;
  fdds::DataWriter* status_writer = nullptr;
  fdds::DataWriter* tf_writer = nullptr;  // null without tf.publish
  fdds::DataWriter* tf_static_writer = nullptr;
  fdds::DataWriter* diagnostics_writer = nullptr;
  fdds::DataWriter* map_points_writer = nullptr;
  // Reused for every write; camera and frame ids are set once.
  geometry_msgs::msg::dds_::PoseStamped_ pose_msg;
  geometry_msgs::msg::dds_::PoseWithCovarianceStamped_ pose_cov_msg;
  sextant::msg::dds_::CameraPose_ camera_pose_msg;
  sextant::msg::dds_::Status_ status_msg;
  tf2_msgs::msg::dds_::TFMessage_ tf_msg;  // one transform: map -> camera or map -> odom
  diagnostic_msgs::msg::dds_::DiagnosticArray_ diagnostics_msg;
  // The publish thread's copy of the odometry (odom -> base); refreshed when new.
  internal::TransformHistory odometry;
  std::atomic<std::uint64_t> tf_skipped{0};

  // This camera's entities go; the participant and its topics stay for the other cameras (and
  // go with the last of them).
  ~Impl() {
    if (participant == nullptr) return;
    if (publisher != nullptr) {
      publisher->delete_contained_entities();
      participant->delete_publisher(publisher);
    }
    if (subscriber != nullptr) {
      subscriber->delete_contained_entities();
      participant->delete_subscriber(subscriber);
    }
  }

  fdds::Topic* MakeTopic(fdds::TopicDataType* type, std::string_view name) {
    return shared->impl().Topic(type, name);
  }

  fdds::DataWriter* MakeWriter(fdds::Topic* topic, const fdds::DataWriterQos& qos) {
    fdds::DataWriter* writer =
        publisher->create_datawriter(topic, qos, &listener, fdds::StatusMask::all());
    if (writer == nullptr) {
      throw IoError(fmt::format("DDS: cannot create the writer of '{}' (Fast DDS's log says why)",
                                topic->get_name()));
    }
    return writer;
  }

  void MakeReader(fdds::Topic* topic, const fdds::DataReaderQos& qos) {
    if (subscriber->create_datareader(topic, qos, inputs.get(), fdds::StatusMask::all()) ==
        nullptr) {
      throw IoError(fmt::format("DDS: cannot create the reader of '{}' (Fast DDS's log says why)",
                                topic->get_name()));
    }
  }

  void CreateWriters() {
    const fdds::DataWriterQos pose_qos = internal::PoseWriterQos(
        publisher, options.profiles, options.deadline_ms, options.pose_reliability);
    const fdds::DataWriterQos status_qos = internal::StatusWriterQos(publisher, options.profiles);
    // Like AMCL's amcl_pose: a late subscriber gets the last pose (transient local, depth 1).
    fdds::DataWriterQos pose_cov_qos = pose_qos;
    pose_cov_qos.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
    // Latched and large (a map of 100k points is 1.2 MB), published once per map.
    fdds::DataWriterQos latched_qos = status_qos;
    latched_qos.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
    latched_qos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
    latched_qos.endpoint().history_memory_policy =
        eprosima::fastrtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
    // tf2 listeners expect samples in order, without a deadline on every transform.
    fdds::DataWriterQos tf_qos = pose_qos;
    tf_qos.deadline().period = eprosima::fastrtps::c_TimeInfinite;
    fdds::DataWriterQos diagnostics_qos = status_qos;
    diagnostics_qos.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
    diagnostics_qos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;

    const std::string& camera = options.camera;
    pose_writer = MakeWriter(MakeTopic(new geometry_msgs::msg::dds_::PoseStamped_PubSubType(),
                                       TopicName(TopicKind::kPose, camera)),
                             pose_qos);
    pose_cov_writer =
        MakeWriter(MakeTopic(new geometry_msgs::msg::dds_::PoseWithCovarianceStamped_PubSubType(),
                             TopicName(TopicKind::kPoseCov, camera)),
                   pose_cov_qos);
    camera_pose_writer = MakeWriter(MakeTopic(new sextant::msg::dds_::CameraPose_PubSubType(),
                                              TopicName(TopicKind::kCameraPose, camera)),
                                    pose_qos);
    status_writer = MakeWriter(MakeTopic(new sextant::msg::dds_::Status_PubSubType(),
                                         TopicName(TopicKind::kStatus, camera)),
                               status_qos);
    if (options.tf.publish && options.tf.role != TfOptions::Role::kRigCamera) {
      tf_writer =
          MakeWriter(MakeTopic(new tf2_msgs::msg::dds_::TFMessage_PubSubType(), kTfTopic), tf_qos);
    }
    if (options.tf.publish && options.tf.role != TfOptions::Role::kRigBody) {
      if (!options.tf.base_frame.empty()) {
        tf_static_writer =
            MakeWriter(MakeTopic(new tf2_msgs::msg::dds_::TFMessage_PubSubType(), kTfStaticTopic),
                       latched_qos);
      }
    }
    if (options.publish_diagnostics) {
      diagnostics_writer =
          MakeWriter(MakeTopic(new diagnostic_msgs::msg::dds_::DiagnosticArray_PubSubType(),
                               kDiagnosticsTopic),
                     diagnostics_qos);
    }
    if (options.publish_map_points) {
      map_points_writer = MakeWriter(
          MakeTopic(new sensor_msgs::msg::dds_::PointCloud2_PubSubType(), MapPointsTopic(camera)),
          latched_qos);
    }
  }

  void CreateReaders() {
    const bool read_odometry = options.tf.publish && !options.tf.odom_frame.empty() &&
                               options.tf.role != TfOptions::Role::kRigCamera;
    if (!options.read_initial_pose && !read_odometry) return;
    inputs = std::make_unique<InputListener>(options);
    subscriber = participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT, nullptr);
    if (subscriber == nullptr) throw IoError("DDS: cannot create a subscriber");
    if (options.read_initial_pose) {
      // Reliable, as RViz and `ros2 topic pub` send it: a one-shot message must not be lost.
      fdds::DataReaderQos qos = internal::PoseReaderQos(true, 1);
      MakeReader(MakeTopic(new geometry_msgs::msg::dds_::PoseWithCovarianceStamped_PubSubType(),
                           kInitialPoseTopic),
                 qos);
    }
    if (read_odometry) {
      // Best effort matches every odometry writer, reliable or not.
      MakeReader(MakeTopic(new tf2_msgs::msg::dds_::TFMessage_PubSubType(), kTfTopic),
                 internal::PoseReaderQos(false, 32));
    }
  }

  void PublishStaticTransform() {
    if (tf_static_writer == nullptr) return;
    tf2_msgs::msg::dds_::TFMessage_ message;
    message.transforms().resize(1);
    auto& t = message.transforms()[0];
    ToWireNow(&t.header().stamp());
    // In the odometry tree and in a rig the camera hangs below the base; alone without odometry,
    // the base below the camera (a frame has one parent).
    if (options.tf.odom_frame.empty() && options.tf.role == TfOptions::Role::kCamera) {
      t.header().frame_id(camera_frame);
      t.child_frame_id(options.tf.base_frame);
      internal::ToWire(options.tf.base_from_camera.Inverse(), &t.transform());
    } else {
      t.header().frame_id(options.tf.base_frame);
      t.child_frame_id(camera_frame);
      internal::ToWire(options.tf.base_from_camera, &t.transform());
    }
    if (!tf_static_writer->write(&message)) {
      throw IoError("DDS: the static transform could not be written");
    }
  }

  static void ToWireNow(builtin_interfaces::msg::dds_::Time_* stamp) {
    timespec now{};
    clock_gettime(CLOCK_REALTIME, &now);
    internal::ToWire(static_cast<std::int64_t>(now.tv_sec) * 1'000'000'000 + now.tv_nsec, stamp);
  }

  // The frame's transform: map -> camera, or map -> odom from the odometry at its time. False
  // when there is nothing to write (no odometry then).
  bool FillTransform(const PoseSample& sample) {
    auto& t = tf_msg.transforms()[0];
    internal::ToWire(sample.stamp_ns, &t.header().stamp());
    if (options.tf.odom_frame.empty()) {
      internal::ToWire(sample.world_from_cam, &t.transform());
      return true;
    }
    inputs->odometry().TakeNewest(&odometry);
    const auto max_age_ns = static_cast<std::int64_t>(options.tf.max_odom_age_s * 1e9);
    const std::optional<Rigid3> odom_from_base = odometry.Lookup(sample.stamp_ns, max_age_ns);
    if (!odom_from_base) {
      tf_skipped.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    const Rigid3 map_from_odom =
        sample.world_from_cam * options.tf.base_from_camera.Inverse() * odom_from_base->Inverse();
    internal::ToWire(map_from_odom, &t.transform());
    return true;
  }
};

Publisher::Publisher(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Publisher::~Publisher() = default;

std::unique_ptr<Publisher> Publisher::Create(const PublisherOptions& options) {
  options.Check();
  ParticipantOptions participant;
  participant.domain = options.domain;
  participant.profiles = options.profiles;
  participant.allow_lan = options.allow_lan;
  participant.enclave = options.enclave;
  participant.discovery_server = options.discovery_server;
  participant.name = "sextant/" + options.camera;
  return Create(options, Participant::Create(participant));
}

std::unique_ptr<Publisher> Publisher::Create(const PublisherOptions& options,
                                             std::shared_ptr<Participant> participant) {
  options.Check();
  const ParticipantOptions& shared = participant->options();
  if (shared.domain != options.domain || shared.profiles != options.profiles ||
      shared.allow_lan != options.allow_lan ||
      shared.discovery_server != options.discovery_server ||
      shared.enclave.has_value() != options.enclave.has_value() ||
      (shared.enclave && shared.enclave->certificate != options.enclave->certificate)) {
    throw InputError(fmt::format(
        "camera '{}': its domain, profiles, allow_lan, discovery_server and enclave must be the "
        "shared participant's (domain {})",
        options.camera, shared.domain));
  }
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->camera_frame = options.tf.CameraFrame(options.camera);
  impl->shared = std::move(participant);
  impl->participant = impl->shared->impl().participant;
  impl->publisher = impl->participant->create_publisher(fdds::PUBLISHER_QOS_DEFAULT, nullptr);
  if (impl->publisher == nullptr) throw IoError("DDS: cannot create a publisher");
  impl->CreateWriters();
  impl->CreateReaders();

  impl->pose_msg.header().frame_id(options.frame_id);
  impl->pose_cov_msg.header().frame_id(options.frame_id);
  impl->camera_pose_msg.camera(options.camera);
  impl->camera_pose_msg.frame_id(options.frame_id);
  impl->status_msg.camera(options.camera);
  impl->tf_msg.transforms().resize(1);
  impl->tf_msg.transforms()[0].header().frame_id(options.frame_id);
  impl->tf_msg.transforms()[0].child_frame_id(
      options.tf.odom_frame.empty() ? impl->camera_frame : options.tf.odom_frame);
  impl->PublishStaticTransform();
  spdlog::debug("DDS: publishing camera '{}' on domain {} ({})", options.camera, options.domain,
                options.profiles.empty()
                    ? std::string(options.allow_lan ? "all interfaces" : "loopback only")
                    : options.profiles.string());
  return std::unique_ptr<Publisher>(new Publisher(std::move(impl)));
}

bool Publisher::PublishPose(const PoseSample& sample) noexcept {
  Impl& m = *impl_;
  internal::ToWire(sample.stamp_ns, &m.pose_msg.header().stamp());
  internal::ToWire(sample.world_from_cam, &m.pose_msg.pose());
  m.pose_cov_msg.header().stamp(m.pose_msg.header().stamp());
  m.pose_cov_msg.pose().pose(m.pose_msg.pose());
  internal::ToWire(sample.covariance, &m.pose_cov_msg.pose().covariance());
  internal::ToWire(sample, &m.camera_pose_msg);
  // Every writer is tried even when one fails, so one slow topic does not starve the others.
  // A lost frame has no pose: the ROS topics carry only real poses (a ROS node cannot tell a
  // placeholder from a pose), the rich topic says the frame was lost.
  try {
    bool ok = true;
    if (sample.state != TrackingState::kLost) {
      ok = m.pose_writer->write(&m.pose_msg);
      ok = m.pose_cov_writer->write(&m.pose_cov_msg) && ok;
      if (m.tf_writer != nullptr && m.FillTransform(sample)) {
        ok = m.tf_writer->write(&m.tf_msg) && ok;
      }
    }
    ok = m.camera_pose_writer->write(&m.camera_pose_msg) && ok;
    return ok;
  } catch (...) {  // Fast DDS's write is not noexcept (it allocates for reliable writers)
    return false;
  }
}

bool Publisher::PublishDiagnostics(const DiagnosticsSample& diagnostics) noexcept {
  if (impl_->diagnostics_writer == nullptr) return false;
  try {
    internal::ToWire(diagnostics, &impl_->diagnostics_msg);
    return impl_->diagnostics_writer->write(&impl_->diagnostics_msg);
  } catch (const std::exception& e) {
    spdlog::error("DDS: cannot publish the diagnostics: {}", e.what());
    return false;
  }
}

bool Publisher::PublishMapPoints(const std::vector<Eigen::Vector3d>& points) noexcept {
  if (impl_->map_points_writer == nullptr) return false;
  try {
    sensor_msgs::msg::dds_::PointCloud2_ cloud;
    cloud.header().frame_id(impl_->options.frame_id);
    Impl::ToWireNow(&cloud.header().stamp());
    internal::ToWire(points, &cloud);
    return impl_->map_points_writer->write(&cloud);
  } catch (const std::exception& e) {
    spdlog::error("DDS: cannot publish the map points: {}", e.what());
    return false;
  }
}

bool Publisher::TakeInitialPose(InitialPose* pose) {
  return impl_->inputs != nullptr && impl_->options.read_initial_pose &&
         impl_->inputs->initial_pose().TakeNewest(pose);
}

void Publisher::SetMapBounds(const Eigen::Vector3d& min, const Eigen::Vector3d& max) {
  if (impl_->inputs) impl_->inputs->SetMapBounds(min, max);
}

InputCounters Publisher::input_counters() const {
  return impl_->inputs ? impl_->inputs->Counters() : InputCounters{};
}

std::uint64_t Publisher::odometry_received() const {
  return impl_->inputs ? impl_->inputs->odometry_received() : 0;
}

std::uint64_t Publisher::tf_skipped() const {
  return impl_->tf_skipped.load(std::memory_order_relaxed);
}

bool Publisher::PublishStatus(const StatusSample& status) noexcept {
  try {
    internal::ToWire(status, &impl_->status_msg);
  } catch (const std::exception& e) {  // std::bad_alloc from the strings
    spdlog::error("DDS: cannot prepare the status sample: {}", e.what());
    return false;
  }
  return impl_->status_writer->write(&impl_->status_msg);
}

bool Publisher::FlushStatus(double seconds) noexcept {
  try {
    const auto nanoseconds = static_cast<std::int64_t>(seconds * 1e9);
    const eprosima::fastrtps::Duration_t timeout(
        static_cast<std::int32_t>(nanoseconds / 1000000000),
        static_cast<std::uint32_t>(nanoseconds % 1000000000));
    return impl_->status_writer->wait_for_acknowledgments(timeout) == ReturnCode_t::RETCODE_OK;
  } catch (...) {
    return false;
  }
}

int Publisher::matched_pose_readers() const {
  int most = 0;
  for (fdds::DataWriter* writer :
       {impl_->pose_writer, impl_->pose_cov_writer, impl_->camera_pose_writer}) {
    fdds::PublicationMatchedStatus status;
    if (writer->get_publication_matched_status(status) == ReturnCode_t::RETCODE_OK) {
      most = std::max(most, status.current_count);
    }
  }
  return most;
}

const PublisherOptions& Publisher::options() const { return impl_->options; }

}  // namespace sextant::dds
