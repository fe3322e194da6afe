#include "sextant/dds/publisher.h"

#include <algorithm>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include "convert.h"
#include "participant.h"
#include "sextant/core/error.h"
#include "sextant/dds/topics.h"
#include "sextantPubSubTypes.h"

namespace sextant::dds {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

void PublisherOptions::Check() const {
  internal::CheckDomainAndProfiles(domain, profiles);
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

}  // namespace

struct Publisher::Impl {
  PublisherOptions options;
  WriterListener listener;
  fdds::DomainParticipant* participant = nullptr;
  fdds::DataWriter* pose_writer = nullptr;
  fdds::DataWriter* pose_cov_writer = nullptr;
  fdds::DataWriter* camera_pose_writer = nullptr;
  fdds::DataWriter* status_writer = nullptr;
  // Reused for every write; camera and frame_id are set once.
  geometry_msgs::msg::dds_::PoseStamped_ pose_msg;
  geometry_msgs::msg::dds_::PoseWithCovarianceStamped_ pose_cov_msg;
  sextant::msg::dds_::CameraPose_ camera_pose_msg;
  sextant::msg::dds_::Status_ status_msg;

  ~Impl() { internal::DeleteParticipant(participant); }

  fdds::Topic* MakeTopic(fdds::TopicDataType* type, TopicKind kind) {
    fdds::TypeSupport support(type);
    if (support.register_type(participant) != ReturnCode_t::RETCODE_OK) {
      throw IoError(fmt::format("DDS: cannot register type {}", support.get_type_name()));
    }
    const std::string name = TopicName(kind, options.camera);
    fdds::Topic* topic =
        participant->create_topic(name, support.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    if (topic == nullptr) throw IoError(fmt::format("DDS: cannot create topic '{}'", name));
    return topic;
  }

  fdds::DataWriter* MakeWriter(fdds::Publisher* publisher, fdds::Topic* topic,
                               const fdds::DataWriterQos& qos) {
    fdds::DataWriter* writer =
        publisher->create_datawriter(topic, qos, &listener, fdds::StatusMask::all());
    if (writer == nullptr) {
      throw IoError(fmt::format("DDS: cannot create the writer of '{}' (Fast DDS's log says why)",
                                topic->get_name()));
    }
    return writer;
  }
};

Publisher::Publisher(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Publisher::~Publisher() = default;

std::unique_ptr<Publisher> Publisher::Create(const PublisherOptions& options) {
  options.Check();
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->participant = internal::CreateParticipant(
      options.domain, internal::ParticipantQos(options.domain, options.profiles, options.allow_lan,
                                               "sextant/" + options.camera));

  fdds::Publisher* publisher =
      impl->participant->create_publisher(fdds::PUBLISHER_QOS_DEFAULT, nullptr);
  if (publisher == nullptr) throw IoError("DDS: cannot create a publisher");
  const fdds::DataWriterQos pose_qos = internal::PoseWriterQos(
      publisher, options.profiles, options.deadline_ms, options.pose_reliability);
  const fdds::DataWriterQos status_qos = internal::StatusWriterQos(publisher, options.profiles);

  impl->pose_writer = impl->MakeWriter(
      publisher,
      impl->MakeTopic(new geometry_msgs::msg::dds_::PoseStamped_PubSubType(), TopicKind::kPose),
      pose_qos);
  impl->pose_cov_writer = impl->MakeWriter(
      publisher,
      impl->MakeTopic(new geometry_msgs::msg::dds_::PoseWithCovarianceStamped_PubSubType(),
                      TopicKind::kPoseCov),
      pose_qos);
  impl->camera_pose_writer = impl->MakeWriter(
      publisher,
      impl->MakeTopic(new sextant::msg::dds_::CameraPose_PubSubType(), TopicKind::kCameraPose),
      pose_qos);
  impl->status_writer = impl->MakeWriter(
      publisher, impl->MakeTopic(new sextant::msg::dds_::Status_PubSubType(), TopicKind::kStatus),
      status_qos);

  impl->pose_msg.header().frame_id(options.frame_id);
  impl->pose_cov_msg.header().frame_id(options.frame_id);
  impl->camera_pose_msg.camera(options.camera);
  impl->camera_pose_msg.frame_id(options.frame_id);
  impl->status_msg.camera(options.camera);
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
    }
    ok = m.camera_pose_writer->write(&m.camera_pose_msg) && ok;
    return ok;
  } catch (...) {  // Fast DDS's write is not noexcept (it allocates for reliable writers)
    return false;
  }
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
