#include "sextant/view/view_server.h"
#include "sextant/core/clock.h"

#include <arpa/inet.h>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <map>
#include <mutex>
#include <optional>
#include <vector>

#include "sextant/core/error.h"
#include "sextant/view/foxglove_protocol.h"
#include "sextant/view/messages.h"
#include "web_files.h"
#include "web_transport.h"

namespace sextant::view {
namespace {

// The trajectory goes out whole, so at most this often (the page takes it once, then follows
// the poses; Foxglove redraws it each time).
constexpr std::chrono::milliseconds kTrajectoryPeriod{1000};

bool IsIpAddress(const std::string& text) {
  unsigned char buffer[sizeof(in6_addr)];
  return inet_pton(AF_INET, text.c_str(), buffer) == 1 ||
         inet_pton(AF_INET6, text.c_str(), buffer) == 1;
}

}  // namespace

void ViewServerOptions::Check() const {
  if (port < 1 || port > 65535) {
    throw InputError(fmt::format("port: {} is not a TCP port (1..65535)", port));
  }
  if (!IsIpAddress(bind)) {
    throw InputError(
        fmt::format("bind: '{}' is not an IP address (127.0.0.1: this machine only; 0.0.0.0: every "
                    "interface)",
                    bind));
  }
  if (max_trajectory < 2) throw InputError("max_trajectory: must be at least 2");
}

struct ViewServer::Impl {
  struct Latest {
    std::string payload;
    std::uint64_t log_time_ns = 0;
  };
  struct ChannelState {
    Channel channel;
    std::optional<Latest> latest;  // for clients that subscribe later
  };
  struct CameraState {
    ChannelId pose = 0, camera_pose = 0, trajectory = 0, status = 0;
    std::vector<StampedPose> trajectory_poses;
    std::string frame_id;
    std::chrono::steady_clock::time_point trajectory_sent{};
  };

  explicit Impl(const ViewServerOptions& o)
      : options(o),
        files(o.web_dir.empty() ? FindWebDir() : o.web_dir,
              o.three_dir.empty() ? DefaultThreeDir() : o.three_dir),
        session_id(std::to_string(RealtimeNs())) {}

  // Everything below runs under `mutex`.

  ChannelId AddChannel(std::string topic, std::string_view schema_name, std::string schema) {
    const ChannelId id = next_channel++;
    Channel c{id, std::move(topic), "json", std::string(schema_name), std::move(schema)};
    const std::string advertise = AdvertiseMessage(std::span<const Channel>(&c, 1));
    channels[id] = {std::move(c), std::nullopt};
    for (const auto& [client, subscriptions] : clients) transport->SendText(client, advertise);
    return id;
  }

  CameraState& Camera(const std::string& camera) {
    auto [it, added] = cameras.try_emplace(camera);
    if (added) {
      const std::string prefix = "/" + camera;
      CameraState& c = it->second;
      c.pose = AddChannel(prefix + "/pose", kPoseInFrameSchemaName, PoseInFrameSchema());
      c.camera_pose =
          AddChannel(prefix + "/camera_pose", kCameraPoseSchemaName, CameraPoseSchema());
      c.trajectory =
          AddChannel(prefix + "/trajectory", kPosesInFrameSchemaName, PosesInFrameSchema());
      c.status = AddChannel(prefix + "/status", kStatusSchemaName, StatusSchema());
      spdlog::info("view: camera {} appeared", camera);
    }
    return it->second;
  }

  void Publish(ChannelId channel, std::string payload, std::uint64_t log_time_ns, bool droppable) {
    for (const auto& [client, subscriptions] : clients) {
      for (const SubscriptionId s : subscriptions.SubscriptionsOf(channel)) {
        transport->SendBinary(client, MessageDataFrame(s, log_time_ns, payload), droppable);
      }
    }
    channels[channel].latest = Latest{std::move(payload), log_time_ns};
  }

  void OnOpen(ConnectionId client) {
    std::lock_guard lock(mutex);
    clients[client] = {};
    transport->SendText(client, ServerInfoMessage("sextant view", session_id));
    std::vector<Channel> list;
    for (const auto& [id, state] : channels) list.push_back(state.channel);
    transport->SendText(client, AdvertiseMessage(list));  // even empty: the spec wants one
  }

  void OnClose(ConnectionId client) {
    std::lock_guard lock(mutex);
    clients.erase(client);
  }

  void OnText(ConnectionId client, const std::string& text) {
    std::lock_guard lock(mutex);
    const auto it = clients.find(client);
    if (it == clients.end()) return;
    const ClientSubscriptions::Result result =
        it->second.HandleText(text, [this](ChannelId id) { return channels.contains(id); });
    Reply(client, result);
  }

  void OnBinary(ConnectionId client, const std::string& data) {
    std::lock_guard lock(mutex);
    const auto it = clients.find(client);
    if (it != clients.end()) Reply(client, it->second.HandleBinary(data));
  }

  void Reply(ConnectionId client, const ClientSubscriptions::Result& result) {
    for (const std::string& reply : result.replies) transport->SendText(client, reply);
    for (const auto& [subscription, channel] : result.added) {
      const std::optional<Latest>& latest = channels[channel].latest;
      if (latest) {
        transport->SendBinary(
            client, MessageDataFrame(subscription, latest->log_time_ns, latest->payload), false);
      }
    }
  }

  void AddToTrajectory(CameraState& c, const dds::ReceivedPose& pose) {
    c.frame_id = pose.frame_id;
    c.trajectory_poses.push_back({pose.pose.stamp_ns, pose.pose.world_from_cam});
    if (c.trajectory_poses.size() > options.max_trajectory) {
      std::vector<StampedPose> kept;
      for (std::size_t i = 0; i < c.trajectory_poses.size(); i += 2) {
        kept.push_back(c.trajectory_poses[i]);
      }
      kept.back() = c.trajectory_poses.back();  // the path still ends at the camera
      c.trajectory_poses = std::move(kept);
    }
    const auto now = std::chrono::steady_clock::now();
    if (now - c.trajectory_sent >= kTrajectoryPeriod) {
      c.trajectory_sent = now;
      Publish(c.trajectory, PosesInFrameJson(c.frame_id, pose.pose.stamp_ns, c.trajectory_poses),
              static_cast<std::uint64_t>(pose.receive_realtime_ns), true);
    }
  }

  const ViewServerOptions options;
  const WebFiles files;
  const std::string session_id;
  mutable std::mutex mutex;
  ChannelId next_channel = 1;
  std::map<ChannelId, ChannelState> channels;
  std::map<std::string, CameraState> cameras;
  std::map<std::string, ChannelId> map_channels;  // per camera
  std::map<ConnectionId, ClientSubscriptions> clients;
  // Last: destroyed first, so that no handler runs on the rest.
  std::unique_ptr<WebTransport> transport;
};

std::unique_ptr<ViewServer> ViewServer::Start(const ViewServerOptions& options) {
  options.Check();
  auto impl = std::make_unique<Impl>(options);
  Impl* state = impl.get();
  TransportHandlers handlers;
  handlers.on_open = [state](ConnectionId c) { state->OnOpen(c); };
  handlers.on_close = [state](ConnectionId c) { state->OnClose(c); };
  handlers.on_text = [state](ConnectionId c, const std::string& t) { state->OnText(c, t); };
  handlers.on_binary = [state](ConnectionId c, const std::string& b) { state->OnBinary(c, b); };
  handlers.on_http = [state](const std::string& path) { return state->files.Get(path); };
  {
    // The handlers take the mutex: none runs before the transport is in place.
    std::lock_guard lock(state->mutex);
    state->transport = WebTransport::Start(options.bind, options.port,
                                           std::string(kFoxgloveSubprotocol), std::move(handlers));
  }
  return std::unique_ptr<ViewServer>(new ViewServer(std::move(impl)));
}

ViewServer::ViewServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ViewServer::~ViewServer() {
  // Stopped before it is reset: its handlers use `transport`, which reset() nulls first.
  impl_->transport->Stop();
  impl_->transport.reset();
}

void ViewServer::OnPose(const dds::ReceivedPose& pose) {
  std::lock_guard lock(impl_->mutex);
  Impl::CameraState& c = impl_->Camera(pose.camera);
  const auto log_time = static_cast<std::uint64_t>(pose.receive_realtime_ns);
  if (pose.rich) impl_->Publish(c.camera_pose, CameraPoseJson(pose), log_time, true);
  impl_->Publish(c.pose, PoseInFrameJson(pose), log_time, true);
  if (!pose.rich || pose.pose.state != dds::TrackingState::kLost) impl_->AddToTrajectory(c, pose);
}

void ViewServer::OnStatus(const std::string& camera, const dds::StatusSample& status) {
  std::lock_guard lock(impl_->mutex);
  const Impl::CameraState& c = impl_->Camera(camera);
  const std::int64_t now = RealtimeNs();
  impl_->Publish(c.status, StatusJson(camera, now, status), static_cast<std::uint64_t>(now), true);
}

void ViewServer::OnMapPoints(const std::string& camera, const std::string& frame_id,
                             std::span<const float> xyz) {
  std::lock_guard lock(impl_->mutex);
  auto [it, added] = impl_->map_channels.try_emplace(camera);
  if (added) {
    it->second = impl_->AddChannel(camera.empty() ? "/map_points" : "/" + camera + "/map_points",
                                   kPointCloudSchemaName, PointCloudSchema());
  }
  const std::int64_t now = RealtimeNs();
  // Never dropped: it comes once.
  impl_->Publish(it->second, PointCloudJson(frame_id, now, xyz), static_cast<std::uint64_t>(now),
                 false);
}

int ViewServer::port() const { return impl_->transport->port(); }

std::size_t ViewServer::clients() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->clients.size();
}

}  // namespace sextant::view
