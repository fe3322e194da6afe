// The server side of the Foxglove WebSocket protocol v1 (foxglove/ws-protocol, docs/spec.md),
// JSON message encoding, without the transport: what `sextant view` says and how it reads its
// clients. Subprotocol "foxglove.websocket.v1".
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace sextant::view {

inline constexpr std::string_view kFoxgloveSubprotocol = "foxglove.websocket.v1";
inline constexpr std::uint8_t kMessageDataOpcode = 0x01;

using ChannelId = std::uint32_t;
using SubscriptionId = std::uint32_t;

struct Channel {
  ChannelId id = 0;
  std::string topic;
  std::string encoding = "json";
  std::string schema_name;
  std::string schema;  // JSON Schema, as text
};

enum class StatusLevel { kInfo = 0, kWarning = 1, kError = 2 };

std::string ServerInfoMessage(std::string_view name, std::string_view session_id);
std::string AdvertiseMessage(std::span<const Channel> channels);
std::string StatusMessage(StatusLevel level, std::string_view message);

// A binary Message Data frame: opcode 0x01, subscription id (uint32 LE), log time (uint64 ns
// LE), then the payload.
std::string MessageDataFrame(SubscriptionId subscription, std::uint64_t log_time_ns,
                             std::string_view payload);

// One client's subscriptions, from its subscribe and unsubscribe messages.
class ClientSubscriptions {
 public:
  struct Result {
    std::vector<std::string> replies;  // status messages for the client (its mistakes)
    // Subscriptions made by this message: the server sends them the channel's latest sample.
    std::vector<std::pair<SubscriptionId, ChannelId>> added;
  };

  // Applies one text message. Malformed JSON, unknown ops, unknown channels and reused ids are
  // answered with an error status and change nothing else; `channel_exists` says which
  // channels are advertised.
  Result HandleText(std::string_view text, const std::function<bool(ChannelId)>& channel_exists);
  // A binary client message: this server has no clientPublish or services.
  Result HandleBinary(std::string_view data) const;

  std::vector<SubscriptionId> SubscriptionsOf(ChannelId channel) const;
  std::optional<ChannelId> ChannelOf(SubscriptionId subscription) const;
  std::size_t size() const { return channel_of_.size(); }

 private:
  std::map<SubscriptionId, ChannelId> channel_of_;
};

}  // namespace sextant::view
