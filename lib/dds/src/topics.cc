#include "sextant/dds/topics.h"

#include <array>
#include <utility>

namespace sextant::dds {
namespace {

bool IsAsciiLetter(char c) { return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z'); }
bool IsAsciiDigit(char c) { return c >= '0' && c <= '9'; }

struct TopicPattern {
  TopicKind kind;
  std::string_view prefix;
  std::string_view suffix;
};
constexpr std::array<TopicPattern, 4> kPatterns = {{
    {TopicKind::kPose, "rt/", "/pose"},
    {TopicKind::kPoseCov, "rt/", "/pose_cov"},
    {TopicKind::kCameraPose, "", "/camera_pose"},
    {TopicKind::kStatus, "", "/status"},
}};

}  // namespace

bool IsValidCameraName(std::string_view camera) {
  if (camera.empty() || camera.size() > kMaxCameraNameLength || camera == "all") return false;
  if (!IsAsciiLetter(camera.front())) return false;
  for (char c : camera) {
    if (!IsAsciiLetter(c) && !IsAsciiDigit(c) && c != '_') return false;
  }
  return true;
}

std::string TopicName(TopicKind kind, std::string_view camera) {
  for (const TopicPattern& p : kPatterns) {
    if (p.kind == kind) {
      std::string name(p.prefix);
      name.append(camera);
      name.append(p.suffix);
      return name;
    }
  }
  return {};
}

std::string MapPointsTopic(std::string_view camera) {
  std::string name = "rt/";
  name.append(camera);
  name.append("/map_points");
  return name;
}

TopicAccess TrackerTopics(const std::vector<std::string>& cameras) {
  TopicAccess access;
  for (const std::string& camera : cameras) {
    for (TopicKind kind :
         {TopicKind::kPose, TopicKind::kPoseCov, TopicKind::kCameraPose, TopicKind::kStatus}) {
      access.publish.push_back(TopicName(kind, camera));
    }
    access.publish.push_back(MapPointsTopic(camera));
  }
  for (std::string_view shared : {kTfTopic, kTfStaticTopic, kDiagnosticsTopic}) {
    access.publish.emplace_back(shared);
  }
  access.subscribe = {std::string(kInitialPoseTopic), std::string(kTfTopic)};
  return access;
}

TopicAccess ReaderTopics(const std::vector<std::string>& cameras) {
  TopicAccess access;
  access.subscribe =
      TrackerTopics(cameras.empty() ? std::vector<std::string>{"*"} : cameras).publish;
  return access;
}

TopicAccess InitialPoseTopics() { return {{std::string(kInitialPoseTopic)}, {}}; }

std::optional<ParsedTopic> ParseTopicName(std::string_view topic) {
  for (const TopicPattern& p : kPatterns) {
    if (topic.size() <= p.suffix.size() || !topic.ends_with(p.suffix)) continue;
    std::string_view camera = topic.substr(0, topic.size() - p.suffix.size());
    // A ROS topic without "rt/" is still accepted; the camera is what remains.
    if (!p.prefix.empty() && camera.starts_with(p.prefix)) camera.remove_prefix(p.prefix.size());
    if (camera.empty()) return std::nullopt;
    return ParsedTopic{p.kind, std::string(camera)};
  }
  return std::nullopt;
}

}  // namespace sextant::dds
