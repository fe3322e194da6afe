// Fast DDS publisher to Fast DDS subscriber in one process, over loopback UDP (each test its own
// domain, 100..109).
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <functional>
#include <thread>

#include "dds_test_util.h"
#include "sextant/core/error.h"
#include "sextant/dds/publisher.h"
#include "sextant/dds/subscriber.h"
#include "sextant/dds/topics.h"
#include "sextant/testing/data.h"

namespace sextant::dds {
namespace {

using namespace std::chrono_literals;
using testing::Inbox;
using testing::LoopbackProfile;
using testing::MakePose;

PublisherOptions PublisherOn(int domain, const std::string& camera, bool use_profile) {
  PublisherOptions o;
  o.domain = domain;
  o.camera = camera;
  o.frame_id = "fountain";
  if (use_profile) o.profiles = LoopbackProfile();
  return o;
}

SubscriberOptions SubscriberOn(int domain, const std::string& camera, const std::string& topic,
                               bool reliable, bool use_profile) {
  SubscriberOptions o;
  o.domain = domain;
  o.camera = camera;
  o.topic = topic;
  o.reliable = reliable;
  if (use_profile) o.profiles = LoopbackProfile();
  return o;
}

// Publishes frames first, first + 1, ... every 5 ms until `done` or `timeout`; the writers are
// VOLATILE, so nothing sent before a reader matched reaches it. Returns the last frame sent.
std::uint64_t PublishWhile(Publisher& publisher, const std::function<bool()>& done,
                           std::chrono::milliseconds timeout, std::uint64_t first = 1) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  std::uint64_t frame = first;
  for (; !done() && std::chrono::steady_clock::now() < end; ++frame) {
    EXPECT_TRUE(publisher.PublishPose(MakePose(frame)));
    std::this_thread::sleep_for(5ms);
  }
  return frame - 1;
}

std::uint64_t PublishUntil(Publisher& publisher, const Inbox& inbox, std::size_t n,
                           std::chrono::milliseconds timeout) {
  return PublishWhile(
      publisher, [&] { return inbox.pose_count() >= n; }, timeout);
}

void ExpectSamePose(const PoseSample& got, const PoseSample& sent) {
  EXPECT_EQ(got.frame, sent.frame);
  EXPECT_EQ(got.stamp_ns, sent.stamp_ns);
  EXPECT_EQ(got.source_time_s, sent.source_time_s);
  EXPECT_EQ(got.world_from_cam.translation, sent.world_from_cam.translation);
  EXPECT_EQ(got.world_from_cam.rotation.coeffs(), sent.world_from_cam.rotation.coeffs());
  EXPECT_EQ(got.covariance, sent.covariance);
  EXPECT_EQ(got.inliers, sent.inliers);
  EXPECT_EQ(got.matches, sent.matches);
  EXPECT_EQ(got.keypoints, sent.keypoints);
  EXPECT_EQ(got.rms_px, sent.rms_px);
  EXPECT_EQ(got.state, sent.state);
  EXPECT_EQ(got.mode, sent.mode);
  EXPECT_EQ(got.latency.queue_ms, sent.latency.queue_ms);
  EXPECT_EQ(got.latency.extract_ms, sent.latency.extract_ms);
  EXPECT_EQ(got.latency.match_ms, sent.latency.match_ms);
  EXPECT_EQ(got.latency.pose_ms, sent.latency.pose_ms);
  EXPECT_EQ(got.latency.total_ms, sent.latency.total_ms);
}

TEST(TopicsTest, NamesAndParsing) {
  EXPECT_EQ(TopicName(TopicKind::kPose, "cam"), "rt/cam/pose");
  EXPECT_EQ(TopicName(TopicKind::kPoseCov, "cam"), "rt/cam/pose_cov");
  EXPECT_EQ(TopicName(TopicKind::kCameraPose, "cam"), "cam/camera_pose");
  EXPECT_EQ(TopicName(TopicKind::kStatus, "cam"), "cam/status");
  for (TopicKind kind :
       {TopicKind::kPose, TopicKind::kPoseCov, TopicKind::kCameraPose, TopicKind::kStatus}) {
    const auto parsed = ParseTopicName(TopicName(kind, "front_1"));
    ASSERT_TRUE(parsed.has_value());
    EXPECT_EQ(parsed->kind, kind);
    EXPECT_EQ(parsed->camera, "front_1");
  }
  EXPECT_FALSE(ParseTopicName("rt/cam/image").has_value());
  EXPECT_FALSE(ParseTopicName("/pose").has_value());
  EXPECT_TRUE(IsValidCameraName("Cam_2"));
  EXPECT_FALSE(IsValidCameraName("2cam"));
  EXPECT_FALSE(IsValidCameraName("cam-2"));
  EXPECT_FALSE(IsValidCameraName("all"));
  EXPECT_FALSE(IsValidCameraName(""));
  EXPECT_FALSE(IsValidCameraName(std::string(65, 'a')));
  EXPECT_TRUE(IsValidCameraName(std::string(64, 'a')));
}

// Check() names the field it rejects.
void ExpectRejected(const PublisherOptions& o, const std::string& field) {
  try {
    o.Check();
    ADD_FAILURE() << "accepted, expected an error about " << field;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
  }
}

TEST(OptionsTest, PublisherCheckNamesTheField) {
  PublisherOptions ok;
  EXPECT_NO_THROW(ok.Check());
  PublisherOptions o = ok;
  o.domain = 233;
  ExpectRejected(o, "domain");
  o = ok;
  o.camera = "front camera";
  ExpectRejected(o, "camera");
  o = ok;
  o.frame_id = "";
  ExpectRejected(o, "frame_id");
  o = ok;
  o.deadline_ms = -1;
  ExpectRejected(o, "deadline_ms");
  o = ok;
  o.profiles = "/nonexistent/sextant.xml";
  ExpectRejected(o, "/nonexistent/sextant.xml");
  o = ok;
  o.profiles = LoopbackProfile();
  o.allow_lan = true;
  ExpectRejected(o, "allow_lan");
}

TEST(OptionsTest, SubscriberCheckNamesTheField) {
  SubscriberOptions o;
  EXPECT_NO_THROW(o.Check());
  o.topic = "/cam/pose";
  EXPECT_THROW(o.Check(), InputError);
  o.topic = "rt/cam/image";
  EXPECT_THROW(o.Check(), InputError);
  o.topic = "rt/cam/pose";
  EXPECT_NO_THROW(o.Check());
  o.camera = "no way";
  EXPECT_THROW(o.Check(), InputError);
  // A status topic needs a status callback.
  SubscriberOptions status;
  status.domain = 109;
  status.topic = "cam/status";
  EXPECT_THROW(Subscriber::Create(status, [](const ReceivedPose&) {}), InputError);
}

TEST(OptionsTest, MalformedProfilesFileIsAnInputError) {
  sextant::testing::ScratchDir dir;
  const auto path = dir / "broken.xml";
  std::ofstream(path) << "<dds><profiles><participant profile_name=\"x\">";
  PublisherOptions o = PublisherOn(109, "cam", false);
  o.profiles = path;
  try {
    Publisher::Create(o);
    ADD_FAILURE() << "a broken profiles file was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
  }
}

TEST(RoundTripTest, EveryFieldOfTheRichSampleArrives) {
  const auto publisher = Publisher::Create(PublisherOn(101, "cam_a", false));
  Inbox inbox;
  const auto start = std::chrono::steady_clock::now();
  const auto subscriber =
      Subscriber::Create(SubscriberOn(101, "cam_a", "", true, false), inbox.PoseSink());
  const std::uint64_t last = PublishUntil(*publisher, inbox, 1, 5s);
  ASSERT_GE(inbox.pose_count(), 1u) << "no sample within 5 s";
  std::cout
      << "[ measure  ] first rich sample "
      << std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count()
      << " ms after the subscriber was created (frame " << last << " sent)\n";

  // Now matched and reliable: these arrive, every field equal.
  std::vector<PoseSample> sent;
  for (std::uint64_t frame = 1000; frame < 1010; ++frame) {
    sent.push_back(MakePose(frame));
    ASSERT_TRUE(publisher->PublishPose(sent.back()));
    std::this_thread::sleep_for(5ms);
  }
  ASSERT_TRUE(inbox.WaitForPoses(1 + sent.size(), 2s));
  std::vector<ReceivedPose> got;
  for (const ReceivedPose& r : inbox.poses()) {
    if (r.pose.frame >= 1000) got.push_back(r);
  }
  ASSERT_EQ(got.size(), sent.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_TRUE(got[i].rich);
    EXPECT_EQ(got[i].camera, "cam_a");
    EXPECT_EQ(got[i].topic, "cam_a/camera_pose");
    EXPECT_EQ(got[i].frame_id, "fountain");
    ExpectSamePose(got[i].pose, sent[i]);
    // Received after it was stamped, and not long after.
    EXPECT_GT(got[i].receive_realtime_ns, sent[i].stamp_ns);
    EXPECT_LT(got[i].receive_realtime_ns - sent[i].stamp_ns, 1'000'000'000);
  }
}

TEST(RoundTripTest, RosTopicsCarryHeaderPoseAndCovariance) {
  const auto publisher = Publisher::Create(PublisherOn(102, "cam_b", true));
  Inbox pose_inbox, cov_inbox;
  const auto pose_sub = Subscriber::Create(SubscriberOn(102, "", "rt/cam_b/pose", false, true),
                                           pose_inbox.PoseSink());
  const auto cov_sub = Subscriber::Create(SubscriberOn(102, "", "rt/cam_b/pose_cov", true, true),
                                          cov_inbox.PoseSink());
  PublishWhile(
      *publisher, [&] { return pose_inbox.pose_count() > 0 && cov_inbox.pose_count() > 0; }, 5s);
  ASSERT_GE(pose_inbox.pose_count(), 1u);
  ASSERT_GE(cov_inbox.pose_count(), 1u);

  const PoseSample sent = MakePose(777);
  ASSERT_TRUE(publisher->PublishPose(sent));
  // Plain topics carry no frame number: recognise the sample by its translation.
  const auto match = [&](const Inbox& inbox) -> std::optional<ReceivedPose> {
    for (const ReceivedPose& r : inbox.poses()) {
      if (r.pose.world_from_cam.translation == sent.world_from_cam.translation) return r;
    }
    return std::nullopt;
  };
  ASSERT_TRUE(testing::WaitFor([&] { return match(pose_inbox) && match(cov_inbox); }, 2s));
  for (const ReceivedPose& r : {*match(pose_inbox), *match(cov_inbox)}) {
    EXPECT_FALSE(r.rich);
    EXPECT_EQ(r.camera, "cam_b");
    EXPECT_EQ(r.frame_id, "fountain");
    EXPECT_EQ(r.pose.stamp_ns, sent.stamp_ns);
    EXPECT_EQ(r.pose.world_from_cam.rotation.coeffs(), sent.world_from_cam.rotation.coeffs());
  }
  EXPECT_EQ(match(pose_inbox)->topic, "rt/cam_b/pose");
  EXPECT_EQ(match(pose_inbox)->pose.covariance, Matrix6d::Zero());
  EXPECT_EQ(match(cov_inbox)->topic, "rt/cam_b/pose_cov");
  EXPECT_EQ(match(cov_inbox)->pose.covariance, sent.covariance);
}

TEST(RoundTripTest, ReliableAndBestEffortReadersBothMatch) {
  const auto publisher = Publisher::Create(PublisherOn(103, "cam_c", true));
  EXPECT_EQ(publisher->matched_pose_readers(), 0);
  Inbox reliable, best_effort;
  const auto start = std::chrono::steady_clock::now();
  const auto a =
      Subscriber::Create(SubscriberOn(103, "", "rt/cam_c/pose", true, true), reliable.PoseSink());
  const auto b = Subscriber::Create(SubscriberOn(103, "", "rt/cam_c/pose", false, true),
                                    best_effort.PoseSink());
  ASSERT_TRUE(testing::WaitFor([&] { return publisher->matched_pose_readers() == 2; }, 5s))
      << publisher->matched_pose_readers() << " readers matched";
  std::cout
      << "[ measure  ] 2 readers matched on rt/cam_c/pose after "
      << std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count()
      << " ms\n";
  // Each reader needs its own side of the match too before samples reach it.
  PublishWhile(
      *publisher, [&] { return reliable.pose_count() >= 3 && best_effort.pose_count() >= 3; }, 5s);
  EXPECT_GE(reliable.pose_count(), 3u);
  EXPECT_GE(best_effort.pose_count(), 3u);
}

TEST(StatusTest, LateJoinerGetsTheLastStatus) {
  const auto publisher = Publisher::Create(PublisherOn(104, "cam_d", false));
  StatusSample status = testing::MakeStatus();
  status.stalled_stage.clear();
  StatusSample older = status;
  older.state = "starting";
  ASSERT_TRUE(publisher->PublishStatus(older));
  ASSERT_TRUE(publisher->PublishStatus(status));  // KEEP_LAST 1: only this one is kept

  Inbox inbox;
  const auto subscriber = Subscriber::Create(SubscriberOn(104, "cam_d", "", false, false),
                                             inbox.PoseSink(), inbox.StatusSink());
  ASSERT_TRUE(inbox.WaitForStatuses(1, 5s)) << "the late joiner got no status";
  std::this_thread::sleep_for(100ms);
  const auto got = inbox.statuses();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].first, "cam_d");
  const StatusSample& s = got[0].second;
  EXPECT_EQ(s.state, "tracking");
  EXPECT_EQ(s.stalled_stage, "");
  EXPECT_EQ(s.map_path, status.map_path);
  EXPECT_EQ(s.map_id, status.map_id);
  EXPECT_EQ(s.source, status.source);
  EXPECT_EQ(s.message, status.message);
  EXPECT_EQ(s.fps, status.fps);
  EXPECT_EQ(s.uptime_s, status.uptime_s);
  EXPECT_EQ(s.frames_captured, status.frames_captured);
  EXPECT_EQ(s.poses_published, status.poses_published);
  EXPECT_EQ(s.skipped_frames, status.skipped_frames);
  EXPECT_EQ(s.drops, status.drops);
}

TEST(DiscoveryTest, AllCamerasFollowsTwoPublishersAndAFilterExcludesTheOther) {
  Inbox all, only_left;
  const auto start = std::chrono::steady_clock::now();
  const auto all_sub =
      Subscriber::Create(SubscriberOn(105, "", "", false, true), all.PoseSink(), all.StatusSink());
  const auto left_sub =
      Subscriber::Create(SubscriberOn(105, "left", "", false, true), only_left.PoseSink());
  const auto left = Publisher::Create(PublisherOn(105, "left", true));
  const auto right = Publisher::Create(PublisherOn(105, "right", true));
  StatusSample status;
  status.state = "tracking";
  ASSERT_TRUE(right->PublishStatus(status));

  const auto has = [](const Inbox& inbox, const std::string& camera) {
    for (const ReceivedPose& r : inbox.poses()) {
      if (r.camera == camera) return true;
    }
    return false;
  };
  const auto end = std::chrono::steady_clock::now() + 5s;
  for (std::uint64_t frame = 1; !(has(all, "left") && has(all, "right") && has(only_left, "left"));
       ++frame) {
    ASSERT_LT(std::chrono::steady_clock::now(), end) << "not all poses arrived within 5 s";
    EXPECT_TRUE(left->PublishPose(MakePose(frame)));
    EXPECT_TRUE(right->PublishPose(MakePose(frame)));
    std::this_thread::sleep_for(5ms);
  }
  std::cout
      << "[ measure  ] both cameras discovered and received after "
      << std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count()
      << " ms\n";
  EXPECT_EQ(all_sub->readers(), 4);  // camera_pose and status of both
  EXPECT_EQ(left_sub->readers(), 1);
  for (int i = 0; i < 5; ++i) {  // more from right; the filtered subscriber must not see them
    EXPECT_TRUE(right->PublishPose(MakePose(5000 + i)));
    std::this_thread::sleep_for(5ms);
  }
  ASSERT_TRUE(testing::WaitFor(
      [&] {
        for (const ReceivedPose& r : all.poses())
          if (r.pose.frame == 5004) return true;
        return false;
      },
      2s));
  EXPECT_FALSE(has(only_left, "right"));
  for (const ReceivedPose& r : all.poses()) EXPECT_EQ(r.topic, r.camera + "/camera_pose");
  ASSERT_TRUE(all.WaitForStatuses(1, 2s));
  EXPECT_EQ(all.statuses()[0].first, "right");
}

// The loopback settings are UDP only: no participant maps anything in /dev/shm, and no port
// files of the domain are left.
TEST(ShmTest, LoopbackSettingsCreateNothingInDevShm) {
  const int pid = static_cast<int>(getpid());
  {
    const auto with_profile = Publisher::Create(PublisherOn(106, "shm_a", true));
    const auto built_in = Publisher::Create(PublisherOn(106, "shm_b", false));
    Inbox inbox;
    const auto subscriber =
        Subscriber::Create(SubscriberOn(106, "", "", true, true), inbox.PoseSink());
    PublishUntil(*with_profile, inbox, 1, 5s);
    ASSERT_GE(inbox.pose_count(), 1u);
    EXPECT_EQ(testing::DevShmFilesOfProcess(pid), std::vector<std::string>{});
    EXPECT_EQ(testing::DevShmPortFilesOfDomain(106), std::vector<std::string>{});
  }
  EXPECT_EQ(testing::DevShmFilesOfProcess(pid), std::vector<std::string>{});
  EXPECT_EQ(testing::DevShmPortFilesOfDomain(106), std::vector<std::string>{});
}

}  // namespace
}  // namespace sextant::dds
