#include "sextant/view/foxglove_protocol.h"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

namespace sextant::view {
namespace {

void AppendLittleEndian(std::string* out, std::uint64_t value, int bytes) {
  for (int i = 0; i < bytes; ++i) out->push_back(static_cast<char>((value >> (8 * i)) & 0xff));
}

// The protocol's ids are JSON numbers that must fit a uint32.
std::optional<std::uint32_t> Id(const nlohmann::json& j, const char* key) {
  const auto it = j.find(key);
  if (it == j.end() || !it->is_number_unsigned()) return std::nullopt;
  const auto value = it->get<std::uint64_t>();
  if (value > 0xffffffffu) return std::nullopt;
  return static_cast<std::uint32_t>(value);
}

}  // namespace

std::string ServerInfoMessage(std::string_view name, std::string_view session_id) {
  return nlohmann::json{{"op", "serverInfo"},
                        {"name", name},
                        {"capabilities", nlohmann::json::array()},
                        {"sessionId", session_id}}
      .dump();
}

std::string AdvertiseMessage(std::span<const Channel> channels) {
  nlohmann::json list = nlohmann::json::array();
  for (const Channel& c : channels) {
    list.push_back({{"id", c.id},
                    {"topic", c.topic},
                    {"encoding", c.encoding},
                    {"schemaName", c.schema_name},
                    {"schema", c.schema},
                    {"schemaEncoding", "jsonschema"}});
  }
  return nlohmann::json{{"op", "advertise"}, {"channels", list}}.dump();
}

std::string StatusMessage(StatusLevel level, std::string_view message) {
  return nlohmann::json{{"op", "status"}, {"level", static_cast<int>(level)}, {"message", message}}
      .dump();
}

std::string MessageDataFrame(SubscriptionId subscription, std::uint64_t log_time_ns,
                             std::string_view payload) {
  std::string frame;
  frame.reserve(1 + 4 + 8 + payload.size());
  frame.push_back(static_cast<char>(kMessageDataOpcode));
  AppendLittleEndian(&frame, subscription, 4);
  AppendLittleEndian(&frame, log_time_ns, 8);
  frame.append(payload);
  return frame;
}

ClientSubscriptions::Result ClientSubscriptions::HandleText(
    std::string_view text, const std::function<bool(ChannelId)>& channel_exists) {
  Result result;
  auto error = [&result](const std::string& what) {
    result.replies.push_back(StatusMessage(StatusLevel::kError, what));
  };
  // No exceptions: a client's bytes must never reach the server's thread as one.
  const nlohmann::json message = nlohmann::json::parse(text, nullptr, false);
  if (message.is_discarded() || !message.is_object()) {
    error("not a JSON object");
    return result;
  }
  const auto op = message.find("op");
  if (op == message.end() || !op->is_string()) {
    error("a message without a string \"op\"");
    return result;
  }
  if (*op == "subscribe") {
    const auto list = message.find("subscriptions");
    if (list == message.end() || !list->is_array()) {
      error("subscribe: \"subscriptions\" must be an array");
      return result;
    }
    for (const nlohmann::json& s : *list) {
      const std::optional<std::uint32_t> id = s.is_object() ? Id(s, "id") : std::nullopt;
      const std::optional<std::uint32_t> channel =
          s.is_object() ? Id(s, "channelId") : std::nullopt;
      if (!id || !channel) {
        error("subscribe: each subscription needs a uint32 \"id\" and \"channelId\"");
      } else if (channel_of_.contains(*id)) {
        error(fmt::format("subscribe: subscription id {} is already in use", *id));
      } else if (!channel_exists(*channel)) {
        error(fmt::format("subscribe: no channel {}", *channel));
      } else {
        channel_of_[*id] = *channel;
        result.added.emplace_back(*id, *channel);
      }
    }
  } else if (*op == "unsubscribe") {
    const auto list = message.find("subscriptionIds");
    if (list == message.end() || !list->is_array()) {
      error("unsubscribe: \"subscriptionIds\" must be an array");
      return result;
    }
    for (const nlohmann::json& id : *list) {
      const bool known = id.is_number_unsigned() && id.get<std::uint64_t>() <= 0xffffffffu &&
                         channel_of_.erase(id.get<SubscriptionId>()) > 0;
      if (!known) {
        error(fmt::format("unsubscribe: no subscription {}", id.dump()));
      }
    }
  } else {
    error(fmt::format("unsupported op \"{}\" (this server only streams: subscribe, unsubscribe)",
                      op->get<std::string>()));
  }
  return result;
}

ClientSubscriptions::Result ClientSubscriptions::HandleBinary(std::string_view data) const {
  Result result;
  result.replies.push_back(StatusMessage(
      StatusLevel::kError, fmt::format("binary message of {} bytes refused: this server has no "
                                       "clientPublish or services",
                                       data.size())));
  return result;
}

std::vector<SubscriptionId> ClientSubscriptions::SubscriptionsOf(ChannelId channel) const {
  std::vector<SubscriptionId> ids;
  for (const auto& [id, c] : channel_of_) {
    if (c == channel) ids.push_back(id);
  }
  return ids;
}

std::optional<ChannelId> ClientSubscriptions::ChannelOf(SubscriptionId subscription) const {
  const auto it = channel_of_.find(subscription);
  if (it == channel_of_.end()) return std::nullopt;
  return it->second;
}

}  // namespace sextant::view
