#include "sextant/dds/subscriber.h"
#include "sextant/core/clock.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <fastdds/rtps/common/SerializedPayload.h>
#include <condition_variable>
#include <cstring>
#include <ctime>
#include <deque>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <mutex>
#include <set>
#include <thread>
#include <vector>

#include "convert.h"
#include "discovery_qos.h"
#include "qos.h"
#include "sextant/core/error.h"
#include "sextant/dds/publisher.h"
#include "sextant/dds/topics.h"
#include "sextantPubSubTypes.h"

namespace sextant::dds {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

void SubscriberOptions::Check() const {
  internal::CheckDomainAndProfiles(domain, profiles);
  ChooseDiscovery(discovery_server, "discovery_server");  // servers on loopback: at Create
  if (!camera.empty() && !IsValidCameraName(camera)) {
    throw InputError(fmt::format(
        "camera: '{}' is not a camera name ([A-Za-z][A-Za-z0-9_]*, at most {} characters); "
        "leave it empty for all cameras",
        camera, kMaxCameraNameLength));
  }
  if (!topic.empty()) {
    if (topic.front() == '/') {
      throw InputError(fmt::format(
          "topic: '{}' starts with '/': give the DDS name (the ROS topic /cam/pose is rt/cam/pose)",
          topic));
    }
    if (!ParseTopicName(topic)) {
      throw InputError(fmt::format(
          "topic: '{}' ends in none of /pose, /pose_cov, /camera_pose, /status, so its type is "
          "unknown",
          topic));
    }
  }
}

namespace {

// The registered (DDS) type name each topic kind carries.
std::string TypeName(TopicKind kind) {
  switch (kind) {
    case TopicKind::kPose:
      return geometry_msgs::msg::dds_::PoseStamped_PubSubType().getName();
    case TopicKind::kPoseCov:
      return geometry_msgs::msg::dds_::PoseWithCovarianceStamped_PubSubType().getName();
    case TopicKind::kCameraPose:
      return sextant::msg::dds_::CameraPose_PubSubType().getName();
    case TopicKind::kStatus:
      return sextant::msg::dds_::Status_PubSubType().getName();
  }
  return {};
}

// The ROS names of a DDS topic and type: rt/cam/pose -> /cam/pose (Sextant's own topics have
// no rt/ prefix: cam/camera_pose -> /cam/camera_pose), and
// geometry_msgs::msg::dds_::PoseStamped_ -> geometry_msgs/msg/PoseStamped.
std::string RosTopicName(const std::string& dds_topic) {
  return "/" + (dds_topic.rfind("rt/", 0) == 0 ? dds_topic.substr(3) : dds_topic);
}

std::string RosTypeName(std::string dds_type) {
  if (const std::size_t at = dds_type.find("::dds_::"); at != std::string::npos) {
    dds_type.erase(at, 6);
  }
  if (!dds_type.empty() && dds_type.back() == '_') dds_type.pop_back();
  std::string ros;
  for (std::size_t i = 0; i < dds_type.size(); ++i) {
    if (dds_type.compare(i, 2, "::") == 0) {
      ros += '/';
      ++i;
    } else {
      ros += dds_type[i];
    }
  }
  return ros;
}

fdds::TopicDataType* NewTypeSupport(TopicKind kind) {
  switch (kind) {
    case TopicKind::kPose:
      return new geometry_msgs::msg::dds_::PoseStamped_PubSubType();
    case TopicKind::kPoseCov:
      return new geometry_msgs::msg::dds_::PoseWithCovarianceStamped_PubSubType();
    case TopicKind::kCameraPose:
      return new sextant::msg::dds_::CameraPose_PubSubType();
    case TopicKind::kStatus:
      return new sextant::msg::dds_::Status_PubSubType();
  }
  return nullptr;
}

// One reader and the sample it takes into; runs the callbacks on Fast DDS's threads.
class Reader : public fdds::DataReaderListener {
 public:
  Reader(TopicKind kind, std::string topic, std::string camera, const PoseCallback* on_pose,
         const StatusCallback* on_status, const SerializedCallback* on_serialized)
      : kind_(kind),
        topic_(std::move(topic)),
        camera_(std::move(camera)),
        on_pose_(on_pose),
        on_status_(on_status),
        on_serialized_(on_serialized),
        type_(NewTypeSupport(kind)) {
    serialized_.topic = topic_;
    serialized_.ros_topic = RosTopicName(topic_);
    serialized_.ros_type = RosTypeName(TypeName(kind));
  }

  void on_data_available(fdds::DataReader* reader) override {
    // Each receive thread (one per port) may call this; the sample buffers are shared.
    std::lock_guard lock(mutex_);
    try {
      switch (kind_) {
        case TopicKind::kPose:
          TakeAll(reader, &pose_, [&](std::int64_t received) {
            ReceivedPose r = Plain(pose_.header(), received);
            r.pose.world_from_cam = internal::FromWire(pose_.pose());
            (*on_pose_)(r);
          });
          break;
        case TopicKind::kPoseCov:
          TakeAll(reader, &pose_cov_, [&](std::int64_t received) {
            ReceivedPose r = Plain(pose_cov_.header(), received);
            r.pose.world_from_cam = internal::FromWire(pose_cov_.pose().pose());
            r.pose.covariance = internal::FromWire(pose_cov_.pose().covariance());
            (*on_pose_)(r);
          });
          break;
        case TopicKind::kCameraPose:
          TakeAll(reader, &camera_pose_, [&](std::int64_t received) {
            ReceivedPose r;
            r.camera = camera_pose_.camera().to_string();
            r.topic = topic_;
            r.frame_id = camera_pose_.frame_id().to_string();
            r.pose = internal::FromWire(camera_pose_);
            r.receive_realtime_ns = received;
            r.rich = true;
            (*on_pose_)(r);
          });
          break;
        case TopicKind::kStatus:
          TakeAll(reader, &status_, [&](std::int64_t) {
            (*on_status_)(status_.camera().to_string(), internal::FromWire(status_));
          });
          break;
      }
    } catch (const std::exception& e) {  // a callback's error must not end Fast DDS's thread
      spdlog::error("DDS: reading '{}': {}", topic_, e.what());
    }
  }

  void on_requested_incompatible_qos(fdds::DataReader*,
                                     const fdds::RequestedIncompatibleQosStatus& status) override {
    spdlog::warn(
        "DDS: a writer of '{}' does not offer the QoS this reader requests: policy {} ({})", topic_,
        static_cast<std::uint32_t>(status.last_policy_id),
        internal::QosPolicyName(status.last_policy_id));
  }

 private:
  template <typename Message, typename Handle>
  void TakeAll(fdds::DataReader* reader, Message* message, Handle handle) {
    fdds::SampleInfo info;
    while (reader->take_next_sample(message, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      std::int64_t received = info.reception_timestamp.to_ns();
      if (received <= 0) received = RealtimeNs();
      if (*on_serialized_) Serialized(message, received, info.source_timestamp.to_ns());
      handle(received);
    }
  }

  // Serializes the sample again with its type support (this reader's own buffers, reused).
  void Serialized(void* message, std::int64_t received, std::int64_t source) {
    const std::uint32_t size = type_->getSerializedSizeProvider(message)();
    payload_.reserve(size);
    if (!type_->serialize(message, &payload_)) {
      throw IoError(fmt::format("DDS: cannot serialize a sample of '{}' again", topic_));
    }
    const auto* bytes = reinterpret_cast<const std::byte*>(payload_.data);
    serialized_.cdr.assign(bytes, bytes + payload_.length);
    serialized_.receive_realtime_ns = received;
    serialized_.source_realtime_ns = source > 0 ? source : 0;
    (*on_serialized_)(serialized_);
  }

  ReceivedPose Plain(const std_msgs::msg::dds_::Header_& header, std::int64_t received) const {
    ReceivedPose r;
    r.camera = camera_;
    r.topic = topic_;
    r.frame_id = header.frame_id();
    r.pose.stamp_ns = internal::FromWire(header.stamp());
    r.receive_realtime_ns = received;
    return r;
  }

  std::mutex mutex_;
  const TopicKind kind_;
  const std::string topic_;
  const std::string camera_;
  const PoseCallback* on_pose_;
  const StatusCallback* on_status_;
  const SerializedCallback* on_serialized_;
  std::unique_ptr<fdds::TopicDataType> type_;
  eprosima::fastrtps::rtps::SerializedPayload_t payload_;
  SerializedSample serialized_;
  geometry_msgs::msg::dds_::PoseStamped_ pose_;
  geometry_msgs::msg::dds_::PoseWithCovarianceStamped_ pose_cov_;
  sextant::msg::dds_::CameraPose_ camera_pose_;
  sextant::msg::dds_::Status_ status_;
};

// A reader of a ROS topic whose samples only go to the serialized callback (the ROS context
// of a recording): takes into a sample of its type support and serializes it again.
class RawReader : public fdds::DataReaderListener {
 public:
  RawReader(std::string topic, fdds::TopicDataType* type, const SerializedCallback* on_serialized)
      : topic_(std::move(topic)),
        type_(type),
        sample_(type_->createData()),
        on_serialized_(on_serialized) {
    serialized_.topic = topic_;
    serialized_.ros_topic = RosTopicName(topic_);
    serialized_.ros_type = RosTypeName(type_->getName());
  }
  ~RawReader() override { type_->deleteData(sample_); }
  RawReader(const RawReader&) = delete;
  RawReader& operator=(const RawReader&) = delete;

  void on_data_available(fdds::DataReader* reader) override {
    std::lock_guard lock(mutex_);
    try {
      fdds::SampleInfo info;
      while (reader->take_next_sample(sample_, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        std::int64_t received = info.reception_timestamp.to_ns();
        if (received <= 0) received = RealtimeNs();
        payload_.reserve(type_->getSerializedSizeProvider(sample_)());
        if (!type_->serialize(sample_, &payload_)) {
          throw IoError(fmt::format("DDS: cannot serialize a sample of '{}' again", topic_));
        }
        const auto* bytes = reinterpret_cast<const std::byte*>(payload_.data);
        serialized_.cdr.assign(bytes, bytes + payload_.length);
        serialized_.receive_realtime_ns = received;
        const std::int64_t source = info.source_timestamp.to_ns();
        serialized_.source_realtime_ns = source > 0 ? source : 0;
        (*on_serialized_)(serialized_);
      }
    } catch (const std::exception& e) {  // a callback's error must not end Fast DDS's thread
      spdlog::error("DDS: reading '{}': {}", topic_, e.what());
    }
  }

 private:
  std::mutex mutex_;
  const std::string topic_;
  std::unique_ptr<fdds::TopicDataType> type_;
  void* sample_;
  const SerializedCallback* on_serialized_;
  eprosima::fastrtps::rtps::SerializedPayload_t payload_;
  SerializedSample serialized_;
};

// A camera's map points: decodes the PointCloud2's x, y, z float32 fields, wherever its
// point layout puts them.
class MapPointsReader : public fdds::DataReaderListener {
 public:
  MapPointsReader(std::string topic, std::string camera, const MapPointsCallback* on_map_points)
      : topic_(std::move(topic)), camera_(std::move(camera)), on_map_points_(on_map_points) {}

  void on_data_available(fdds::DataReader* reader) override {
    std::lock_guard lock(mutex_);
    try {
      fdds::SampleInfo info;
      while (reader->take_next_sample(&cloud_, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        if (const std::string error = Decode(); !error.empty()) {
          spdlog::warn("DDS: '{}': a point cloud Sextant cannot read: {}", topic_, error);
          continue;
        }
        (*on_map_points_)(camera_, cloud_.header().frame_id(), xyz_);
      }
    } catch (const std::exception& e) {  // a callback's error must not end Fast DDS's thread
      spdlog::error("DDS: reading '{}': {}", topic_, e.what());
    }
  }

 private:
  // Fills xyz_; the reason when the cloud has no float32 x, y, z or is shorter than it says.
  std::string Decode() {
    constexpr std::uint8_t kFloat32 = 7;
    std::uint32_t offsets[3] = {0, 0, 0};
    int found = 0;
    for (int axis = 0; axis < 3; ++axis) {
      const char* name = axis == 0 ? "x" : axis == 1 ? "y" : "z";
      for (const auto& field : cloud_.fields()) {
        if (field.name() == name && field.datatype() == kFloat32 && field.count() == 1) {
          offsets[axis] = field.offset();
          ++found;
          break;
        }
      }
    }
    if (found != 3) return "no float32 fields x, y and z";
    if (cloud_.is_bigendian()) return "big-endian data";
    const std::size_t points = static_cast<std::size_t>(cloud_.width()) * cloud_.height();
    const std::size_t step = cloud_.point_step();
    for (std::uint32_t offset : offsets) {
      if (offset + 4 > step) return "a field beyond point_step";
    }
    if (cloud_.data().size() < points * step) return "less data than width x height x point_step";
    xyz_.resize(3 * points);
    for (std::size_t i = 0; i < points; ++i) {
      for (int axis = 0; axis < 3; ++axis) {
        std::memcpy(&xyz_[3 * i + axis], cloud_.data().data() + i * step + offsets[axis], 4);
      }
    }
    return "";
  }

  std::mutex mutex_;
  const std::string topic_;
  const std::string camera_;
  const MapPointsCallback* on_map_points_;
  sensor_msgs::msg::dds_::PointCloud2_ cloud_;
  std::vector<float> xyz_;
};

}  // namespace

struct Subscriber::Impl : public fdds::DomainParticipantListener {
  SubscriberOptions options;
  PoseCallback on_pose;
  StatusCallback on_status;
  SerializedCallback on_serialized;
  MapPointsCallback on_map_points;
  fdds::DomainParticipant* participant = nullptr;
  fdds::Subscriber* subscriber = nullptr;

  // Discovery callbacks run with Fast DDS's locks held and only touch the queue; readers are
  // made on the worker thread under setup_mutex, which discovery never takes (no lock cycle).
  std::mutex queue_mutex;
  std::condition_variable wake;
  std::deque<ParsedTopic> discovered;  // guarded by queue_mutex
  std::set<std::string> known_topics;  // guarded by queue_mutex
  bool stopping = false;               // guarded by queue_mutex
  mutable std::mutex setup_mutex;
  std::set<std::string> registered_types;                     // guarded by setup_mutex
  std::vector<std::unique_ptr<Reader>> readers;               // guarded by setup_mutex
  std::vector<std::unique_ptr<RawReader>> raw_readers;        // guarded by setup_mutex
  std::vector<std::unique_ptr<MapPointsReader>> map_readers;  // guarded by setup_mutex
  std::thread worker;  // all-cameras mode: makes the readers discovery asks for

  ~Impl() override {
    {
      std::lock_guard lock(queue_mutex);
      stopping = true;
    }
    wake.notify_all();
    if (worker.joinable()) worker.join();
    internal::DeleteParticipant(participant);  // before the readers' listeners go
  }

  bool WantsAll() const { return options.camera.empty() && options.topic.empty(); }

  void on_publisher_discovery(fdds::DomainParticipant*,
                              eprosima::fastrtps::rtps::WriterDiscoveryInfo&& info) override {
    if (!WantsAll()) return;
    if (info.status != eprosima::fastrtps::rtps::WriterDiscoveryInfo::DISCOVERED_WRITER) return;
    const std::string topic = info.info.topicName().to_string();
    const std::optional<ParsedTopic> parsed = ParseTopicName(topic);
    if (!parsed || !IsValidCameraName(parsed->camera)) return;
    const bool wanted =
        parsed->kind == TopicKind::kCameraPose || (parsed->kind == TopicKind::kStatus && on_status);
    if (!wanted || info.info.typeName().to_string() != TypeName(parsed->kind)) return;
    {
      std::lock_guard lock(queue_mutex);
      if (stopping || !known_topics.insert(topic).second) return;
      discovered.push_back(*parsed);
    }
    wake.notify_all();
  }

  void RunWorker() {
    while (true) {
      ParsedTopic next;
      {
        std::unique_lock lock(queue_mutex);
        wake.wait(lock, [&] { return stopping || !discovered.empty(); });
        if (stopping) return;
        next = discovered.front();
        discovered.pop_front();
      }
      const std::string topic = TopicName(next.kind, next.camera);
      try {
        // A camera's latched map points before its poses (as in Create).
        if (next.kind == TopicKind::kCameraPose && on_map_points) MakeMapPointsReader(next.camera);
        if (next.kind == TopicKind::kCameraPose && WantsRosContext()) {
          MakeRawReader<sensor_msgs::msg::dds_::PointCloud2_PubSubType>(MapPointsTopic(next.camera),
                                                                        true);
        }
        MakeReader(next.kind, topic, next.camera);
        spdlog::debug("DDS: reading '{}'", topic);
      } catch (const std::exception& e) {
        spdlog::error("{}", e.what());
      }
    }
  }

  bool WantsRosContext() const {
    return options.ros_context && on_serialized && options.topic.empty();
  }

  // Registers the type once; the caller holds setup_mutex.
  fdds::Topic* MakeTopic(fdds::TopicDataType* type, const std::string& topic_name) {
    fdds::TypeSupport support(type);
    if (registered_types.count(support.get_type_name()) == 0) {
      if (support.register_type(participant) != ReturnCode_t::RETCODE_OK) {
        throw IoError(fmt::format("DDS: cannot register type {}", support.get_type_name()));
      }
      registered_types.insert(support.get_type_name());
    }
    fdds::Topic* topic =
        participant->create_topic(topic_name, support.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    if (topic == nullptr) throw IoError(fmt::format("DDS: cannot create topic '{}'", topic_name));
    return topic;
  }

  // A ROS context topic (reliable, as tf2 and RViz read them; latched ones transient local).
  template <typename PubSubType>
  void MakeRawReader(std::string_view name, bool latched) {
    std::lock_guard lock(setup_mutex);
    const std::string topic_name(name);
    fdds::Topic* topic = MakeTopic(new PubSubType(), topic_name);
    auto reader = std::make_unique<RawReader>(topic_name, new PubSubType(), &on_serialized);
    const fdds::DataReaderQos qos =
        latched ? internal::StatusReaderQos() : internal::PoseReaderQos(true, 100);
    if (subscriber->create_datareader(topic, qos, reader.get(), fdds::StatusMask::all()) ==
        nullptr) {
      throw IoError(fmt::format("DDS: cannot create the reader of '{}'", topic_name));
    }
    raw_readers.push_back(std::move(reader));
  }

  void MakeMapPointsReader(const std::string& camera) {
    std::lock_guard lock(setup_mutex);
    const std::string topic_name = MapPointsTopic(camera);
    fdds::Topic* topic =
        MakeTopic(new sensor_msgs::msg::dds_::PointCloud2_PubSubType(), topic_name);
    auto reader = std::make_unique<MapPointsReader>(topic_name, camera, &on_map_points);
    if (subscriber->create_datareader(topic, internal::StatusReaderQos(), reader.get(),
                                      fdds::StatusMask::all()) == nullptr) {
      throw IoError(fmt::format("DDS: cannot create the reader of '{}'", topic_name));
    }
    map_readers.push_back(std::move(reader));
  }

  void MakeReader(TopicKind kind, const std::string& topic_name, const std::string& camera) {
    std::lock_guard lock(setup_mutex);
    fdds::Topic* topic = MakeTopic(NewTypeSupport(kind), topic_name);
    auto reader =
        std::make_unique<Reader>(kind, topic_name, camera, &on_pose, &on_status, &on_serialized);
    const fdds::DataReaderQos qos = kind == TopicKind::kStatus
                                        ? internal::StatusReaderQos()
                                        : internal::PoseReaderQos(options.reliable, 32);
    if (subscriber->create_datareader(topic, qos, reader.get(), fdds::StatusMask::all()) ==
        nullptr) {
      throw IoError(fmt::format("DDS: cannot create the reader of '{}'", topic_name));
    }
    readers.push_back(std::move(reader));
  }
};

Subscriber::Subscriber(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Subscriber::~Subscriber() = default;

std::unique_ptr<Subscriber> Subscriber::Create(const SubscriberOptions& options,
                                               PoseCallback on_pose, StatusCallback on_status,
                                               SerializedCallback on_serialized) {
  return Create(
      options,
      SubscriberCallbacks{std::move(on_pose), std::move(on_status), std::move(on_serialized), {}});
}

std::unique_ptr<Subscriber> Subscriber::Create(const SubscriberOptions& options,
                                               SubscriberCallbacks callbacks) {
  options.Check();
  if (!callbacks.pose) throw InputError("Subscriber: on_pose is empty");
  PoseCallback& on_pose = callbacks.pose;
  StatusCallback& on_status = callbacks.status;
  SerializedCallback& on_serialized = callbacks.serialized;
  std::optional<ParsedTopic> explicit_topic;
  if (!options.topic.empty()) {
    explicit_topic = ParseTopicName(options.topic);
    if (explicit_topic->kind == TopicKind::kStatus && !on_status) {
      throw InputError(fmt::format("topic: '{}' is a status topic, but no status callback is given",
                                   options.topic));
    }
  }
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->on_pose = std::move(on_pose);
  impl->on_status = std::move(on_status);
  impl->on_serialized = std::move(on_serialized);
  impl->on_map_points = std::move(callbacks.map_points);
  const std::string name =
      "sextant/echo/" + (options.camera.empty() ? std::string("all") : options.camera);
  fdds::DomainParticipantQos qos =
      internal::ParticipantQos(options.domain, options.profiles, false, name);
  // Listing every camera means hearing of writers on topics not read yet: SUPER_CLIENT.
  internal::ApplyDiscovery(
      internal::CheckedDiscovery(options.discovery_server,
                                 options.camera.empty() && options.topic.empty(),
                                 options.profiles.empty()),
      options.profiles.empty(), &qos);
  if (options.enclave) internal::AddSecurity(*options.enclave, &qos);
  impl->participant = internal::CreateParticipant(options.domain, qos, impl.get());
  impl->subscriber = impl->participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT, nullptr);
  if (impl->subscriber == nullptr) throw IoError("DDS: cannot create a subscriber");

  // The context readers first: a writer matches readers in the order their announcements
  // arrive, so the latched map points and tf_static reach a recording before the first pose
  // does, not after `--count` poses have already ended it.
  if (impl->on_map_points && !options.camera.empty() && options.topic.empty()) {
    impl->MakeMapPointsReader(options.camera);
  }
  if (impl->WantsRosContext()) {
    if (!options.camera.empty()) {
      impl->MakeRawReader<sensor_msgs::msg::dds_::PointCloud2_PubSubType>(
          MapPointsTopic(options.camera), true);
    }
    impl->MakeRawReader<tf2_msgs::msg::dds_::TFMessage_PubSubType>(kTfStaticTopic, true);
    impl->MakeRawReader<tf2_msgs::msg::dds_::TFMessage_PubSubType>(kTfTopic, false);
    impl->MakeRawReader<diagnostic_msgs::msg::dds_::DiagnosticArray_PubSubType>(kDiagnosticsTopic,
                                                                                false);
  }
  if (explicit_topic) {
    impl->MakeReader(explicit_topic->kind, options.topic, explicit_topic->camera);
  } else if (!options.camera.empty()) {
    if (impl->on_status) {
      impl->MakeReader(TopicKind::kStatus, TopicName(TopicKind::kStatus, options.camera),
                       options.camera);
    }
    impl->MakeReader(TopicKind::kCameraPose, TopicName(TopicKind::kCameraPose, options.camera),
                     options.camera);
  }
  if (impl->WantsAll()) impl->worker = std::thread([p = impl.get()] { p->RunWorker(); });
  return std::unique_ptr<Subscriber>(new Subscriber(std::move(impl)));
}

int Subscriber::readers() const {
  std::lock_guard lock(impl_->setup_mutex);
  return static_cast<int>(impl_->readers.size());
}

}  // namespace sextant::dds
