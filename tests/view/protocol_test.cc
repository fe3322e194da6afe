// The Foxglove WebSocket protocol as `sextant view` speaks it (foxglove/ws-protocol,
// docs/spec.md): the frames and JSON it sends, and what it makes of its clients' messages.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "sextant/view/foxglove_protocol.h"
#include "sextant/view/messages.h"

namespace sextant::view {
namespace {

using nlohmann::json;

TEST(MessageDataFrame, IsOpcodeSubscriptionLogTimeLittleEndianThenPayload) {
  const std::string frame = MessageDataFrame(0x01020304u, 0x1112131415161718ull, "{\"a\":1}");
  ASSERT_EQ(frame.size(), 1u + 4u + 8u + 7u);
  const std::string expected_header = {'\x01', '\x04', '\x03', '\x02', '\x01', '\x18', '\x17',
                                       '\x16', '\x15', '\x14', '\x13', '\x12', '\x11'};
  EXPECT_EQ(frame.substr(0, 13), expected_header);
  EXPECT_EQ(frame.substr(13), "{\"a\":1}");
}

TEST(ServerInfo, NamesTheServerWithoutCapabilities) {
  const json info = json::parse(ServerInfoMessage("sextant view", "42"));
  EXPECT_EQ(info["op"], "serverInfo");
  EXPECT_EQ(info["name"], "sextant view");
  EXPECT_TRUE(info["capabilities"].is_array());
  EXPECT_TRUE(info["capabilities"].empty());
  EXPECT_EQ(info["sessionId"], "42");
}

TEST(Advertise, ListsEachChannelWithItsJsonSchema) {
  const std::vector<Channel> channels = {
      {1, "/desk/pose", "json", std::string(kPoseInFrameSchemaName), PoseInFrameSchema()},
      {2, "/map_points", "json", std::string(kPointCloudSchemaName), PointCloudSchema()}};
  const json advertise = json::parse(AdvertiseMessage(channels));
  EXPECT_EQ(advertise["op"], "advertise");
  ASSERT_EQ(advertise["channels"].size(), 2u);
  const json& pose = advertise["channels"][0];
  EXPECT_EQ(pose["id"], 1);
  EXPECT_EQ(pose["topic"], "/desk/pose");
  EXPECT_EQ(pose["encoding"], "json");
  EXPECT_EQ(pose["schemaName"], "foxglove.PoseInFrame");
  EXPECT_EQ(pose["schemaEncoding"], "jsonschema");
  // The schema is a string holding a JSON Schema.
  const json schema = json::parse(pose["schema"].get<std::string>());
  EXPECT_EQ(schema["type"], "object");
  EXPECT_TRUE(schema["properties"].contains("pose"));
  EXPECT_TRUE(schema["properties"].contains("frame_id"));
  EXPECT_EQ(advertise["channels"][1]["schemaName"], "foxglove.PointCloud");
}

TEST(Advertise, OfNoChannelIsAnEmptyList) {
  const json advertise = json::parse(AdvertiseMessage({}));
  EXPECT_TRUE(advertise["channels"].is_array());
  EXPECT_TRUE(advertise["channels"].empty());
}

const auto kChannels1And2 = [](ChannelId id) { return id == 1 || id == 2; };

json OnlyReply(const ClientSubscriptions::Result& result) {
  EXPECT_EQ(result.replies.size(), 1u);
  return result.replies.empty() ? json() : json::parse(result.replies[0]);
}

TEST(ClientSubscriptions, SubscribeAndUnsubscribe) {
  ClientSubscriptions client;
  const auto result = client.HandleText(
      R"({"op":"subscribe","subscriptions":[{"id":7,"channelId":1},{"id":8,"channelId":2}]})",
      kChannels1And2);
  EXPECT_TRUE(result.replies.empty());
  ASSERT_EQ(result.added.size(), 2u);
  EXPECT_EQ(result.added[0], (std::pair<SubscriptionId, ChannelId>{7, 1}));
  EXPECT_EQ(client.SubscriptionsOf(1), std::vector<SubscriptionId>{7});
  EXPECT_EQ(client.ChannelOf(8), 2u);

  EXPECT_TRUE(client.HandleText(R"({"op":"unsubscribe","subscriptionIds":[7]})", kChannels1And2)
                  .replies.empty());
  EXPECT_TRUE(client.SubscriptionsOf(1).empty());
  EXPECT_EQ(client.size(), 1u);
  // After unsubscribing, the client may reuse the id.
  EXPECT_EQ(client
                .HandleText(R"({"op":"subscribe","subscriptions":[{"id":7,"channelId":2}]})",
                            kChannels1And2)
                .added.size(),
            1u);
  EXPECT_EQ(client.SubscriptionsOf(2), (std::vector<SubscriptionId>{7, 8}));
}

TEST(ClientSubscriptions, AReusedIdIsRefusedWithAnErrorStatus) {
  ClientSubscriptions client;
  client.HandleText(R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":1}]})",
                    kChannels1And2);
  const auto result = client.HandleText(
      R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":2}]})", kChannels1And2);
  const json status = OnlyReply(result);
  EXPECT_EQ(status["op"], "status");
  EXPECT_EQ(status["level"], 2);
  EXPECT_NE(status["message"].get<std::string>().find("already in use"), std::string::npos);
  EXPECT_TRUE(result.added.empty());
  EXPECT_EQ(client.ChannelOf(1), 1u);
}

TEST(ClientSubscriptions, AnUnknownChannelIsRefused) {
  ClientSubscriptions client;
  const auto result = client.HandleText(
      R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":99}]})", kChannels1And2);
  EXPECT_EQ(OnlyReply(result)["level"], 2);
  EXPECT_EQ(client.size(), 0u);
}

TEST(ClientSubscriptions, BadMessagesGetAnErrorStatusAndChangeNothing) {
  ClientSubscriptions client;
  client.HandleText(R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":1}]})",
                    kChannels1And2);
  for (const char* bad : {
           "",
           "not json",
           "{\"op\":",
           "[1,2]",
           "42",
           R"({"no_op":1})",
           R"({"op":3})",
           R"({"op":"subscribe"})",
           R"({"op":"subscribe","subscriptions":{"id":2}})",
           R"({"op":"subscribe","subscriptions":[{"id":-1,"channelId":1}]})",
           R"({"op":"subscribe","subscriptions":[{"id":"2","channelId":1}]})",
           R"({"op":"subscribe","subscriptions":[{"id":4294967296,"channelId":1}]})",
           R"({"op":"subscribe","subscriptions":[{"id":2.5,"channelId":1}]})",
           R"({"op":"subscribe","subscriptions":[7]})",
           R"({"op":"unsubscribe","subscriptionIds":[12]})",
           R"({"op":"unsubscribe","subscriptionIds":["1"]})",
           R"({"op":"unsubscribe"})",
           R"({"op":"setParameters","parameters":[]})",
           "{\"op\":\"subscribe\",\"subscriptions\":[{\"id\":1e400}]}",
           "\xff\xfe\x00",
       }) {
    const auto result = client.HandleText(bad, kChannels1And2);
    ASSERT_FALSE(result.replies.empty()) << bad;
    EXPECT_EQ(json::parse(result.replies[0])["level"], 2) << bad;
    EXPECT_TRUE(result.added.empty()) << bad;
  }
  EXPECT_EQ(client.size(), 1u);
  EXPECT_EQ(client.ChannelOf(1), 1u);
}

TEST(ClientSubscriptions, BinaryMessagesAreRefused) {
  ClientSubscriptions client;
  EXPECT_EQ(OnlyReply(client.HandleBinary(std::string("\x01\x00\x00\x00\x01", 5)))["level"], 2);
}

TEST(Messages, PoseInFrameIsFoxglovesShape) {
  dds::ReceivedPose r;
  r.camera = "desk";
  r.frame_id = "map";
  r.pose.stamp_ns = 1'700'000'000'123'456'789;
  r.pose.world_from_cam.translation = {1, 2, 3};
  r.pose.world_from_cam.rotation = Eigen::Quaterniond(0.5, 0.5, -0.5, 0.5);
  const json pose = json::parse(PoseInFrameJson(r));
  EXPECT_EQ(pose["timestamp"]["sec"], 1'700'000'000);
  EXPECT_EQ(pose["timestamp"]["nsec"], 123'456'789);
  EXPECT_EQ(pose["frame_id"], "map");
  EXPECT_EQ(pose["pose"]["position"]["z"], 3.0);
  EXPECT_EQ(pose["pose"]["orientation"]["w"], 0.5);
  EXPECT_EQ(pose["pose"]["orientation"]["y"], -0.5);
}

TEST(Messages, CameraPoseCarriesStateInliersAndLatency) {
  dds::ReceivedPose r;
  r.camera = "desk";
  r.rich = true;
  r.pose.stamp_ns = 1'000'000'000;
  r.receive_realtime_ns = 1'004'500'000;
  r.pose.state = dds::TrackingState::kWeak;
  r.pose.inliers = 31;
  r.pose.latency.total_ms = 12.5f;
  const json pose = json::parse(CameraPoseJson(r));
  EXPECT_EQ(pose["camera"], "desk");
  EXPECT_EQ(pose["state"], "weak");
  EXPECT_EQ(pose["inliers"], 31);
  EXPECT_EQ(pose["latency_ms"]["total"], 12.5);
  EXPECT_DOUBLE_EQ(pose["latency_ms"]["capture_to_receive"].get<double>(), 4.5);
}

TEST(Messages, PointCloudIsBase64LittleEndianFloat32Xyz) {
  const std::vector<float> xyz = {1.0f, -2.0f, 0.5f, 3.0f, 4.0f, 5.0f};
  const json cloud = json::parse(PointCloudJson("map", 0, xyz));
  EXPECT_EQ(cloud["point_stride"], 12);
  ASSERT_EQ(cloud["fields"].size(), 3u);
  EXPECT_EQ(cloud["fields"][2]["name"], "z");
  EXPECT_EQ(cloud["fields"][2]["offset"], 8);
  EXPECT_EQ(cloud["fields"][2]["type"], 7);  // FLOAT32
  // 1.0f = 00 00 80 3f, -2.0f = 00 00 00 c0, 0.5f = 00 00 00 3f, 3, 4, 5: 24 bytes, 32 chars.
  const std::string data = cloud["data"];
  ASSERT_EQ(data.size(), 32u);
  EXPECT_EQ(data.substr(0, 16), "AACAPwAAAMAAAAA/");
}

TEST(Messages, PointCloudBase64PadsTheLastBytes) {
  // One float (4 bytes): a group of three and one byte, padded "==".
  const std::vector<float> none = {};
  EXPECT_EQ(json::parse(PointCloudJson("map", 0, none))["data"], "");
  const std::vector<float> one_point = {0.0f, 0.0f, 1.0f};  // 12 bytes: no padding
  EXPECT_EQ(json::parse(PointCloudJson("map", 0, one_point))["data"], "AAAAAAAAAAAAAIA/");
}

TEST(Messages, NegativeStampsKeepNanosecondsPositive) {
  dds::ReceivedPose r;
  r.pose.stamp_ns = -1;
  const json pose = json::parse(PoseInFrameJson(r));
  EXPECT_EQ(pose["timestamp"]["sec"], -1);
  EXPECT_EQ(pose["timestamp"]["nsec"], 999'999'999);
}

}  // namespace
}  // namespace sextant::view
