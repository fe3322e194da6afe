#include <gtest/gtest.h>

#include <chrono>
#include <thread>
#include <vector>

#include "sextant/core/error.h"
#include "sextant/pipeline/pipeline.h"
#include "sextant/testing/alloc_counter.h"
#include "sextant/testing/pose_matchers.h"
#include "synthetic_world.h"

namespace sextant {
namespace {

using namespace std::chrono_literals;
using testing::MakeWorldMap;
using testing::WorldCamera;
using testing::WorldExtractor;
using testing::WorldPose;
using testing::WorldSource;

constexpr double kFps = 30;

struct Record {
  std::uint64_t number = 0, sequence = 0;
  PoseVerdict verdict = PoseVerdict::kLost;
  MatchingMode mode = MatchingMode::kGlobal;
  Rigid3 pose;
  std::int64_t latency_ns = 0;  // capture to publish
  std::uint64_t allocations = 0;
};

// Records every frame into storage reserved up front, so that the sink itself never allocates.
class RecordingSink : public PoseSink {
 public:
  explicit RecordingSink(std::size_t capacity) { records_.reserve(capacity); }
  void Publish(const Frame& frame) noexcept override {
    if (records_.size() == records_.capacity()) return;
    records_.push_back({frame.number, frame.stamp.sequence, frame.result.pose.verdict,
                        frame.result.mode, frame.result.pose.cam_from_world,
                        frame.times.publish_ns - frame.stamp.capture_monotonic_ns,
                        testing::AllocationCount()});
    count_.store(records_.size(), std::memory_order_release);
  }
  std::size_t count() const { return count_.load(std::memory_order_acquire); }
  const std::vector<Record>& records() const { return records_; }

 private:
  std::vector<Record> records_;
  std::atomic<std::size_t> count_{0};
};

// The larger of the rotation (rad) and translation distances.
double PoseError(const Rigid3& a, const Rigid3& b) {
  return std::max(testing::RotationDistance(a, b), testing::TranslationDistance(a, b));
}

struct World {
  Camera camera = WorldCamera();
  std::shared_ptr<KeypointMap> map = MakeWorldMap(800, 7, Eigen::Vector3d::Zero(), camera);

  std::unique_ptr<Localizer> MakeLocalizer(std::shared_ptr<const KeypointMap> m) const {
    return std::make_unique<Localizer>(std::move(m), LocalizerOptions{});
  }
  // One fake extractor per worker, each taking `cost` per frame; `extractors` gets them.
  std::unique_ptr<Pipeline> MakePipeline(const PipelineOptions& options, FrameSource* source,
                                         PoseSink* sink, std::chrono::microseconds cost = {},
                                         std::vector<WorldExtractor*>* extractors = nullptr) const {
    std::vector<std::unique_ptr<ExtractStage>> stages;
    for (int i = 0; i < options.extract_workers; ++i) {
      auto fake = std::make_unique<WorldExtractor>(map, kFps, cost);
      if (extractors) extractors->push_back(fake.get());
      stages.push_back(std::make_unique<ExtractStage>(std::move(fake)));
    }
    return std::make_unique<Pipeline>(
        options, source, std::move(stages),
        std::make_unique<LocateStage>(MakeLocalizer(map), camera, TrackingOptions{}), sink);
  }
};

// The world seen through a fisheye lens: keypoints go through its model on the hot path.
World FisheyeWorld() {
  World world;
  world.camera = Camera::FromParams(CameraModel::kOpenCVFisheye, 640, 480,
                                    {250, 251, 319.5, 239.5, -0.01, 0.002, 0.0005, -0.0001});
  world.map = MakeWorldMap(800, 7, Eigen::Vector3d::Zero(), world.camera);
  return world;
}

void RunToEnd(Pipeline& pipeline) {
  pipeline.Start();
  // Generous: a sanitized Debug build locates a frame in ~0.4 s.
  const auto deadline = std::chrono::steady_clock::now() + 300s;
  while (!pipeline.Finished() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(5ms);
  }
  ASSERT_TRUE(pipeline.Finished()) << "the pipeline did not drain within 300 s";
  pipeline.Stop();
}

// Every frame tracked, none dropped: the options of replays paced "max".
PipelineOptions Lossless(int extract_workers = 1) {
  PipelineOptions options;
  options.policy = DropPolicy::kLossless;
  options.extract_workers = extract_workers;
  return options;
}

class LosslessWorkers : public ::testing::TestWithParam<int> {};

TEST_P(LosslessWorkers, DeliverEveryFrameInOrderAndTrackIt) {
  World world;
  constexpr int kFrames = 120;
  WorldSource source(kFrames, kFps);
  RecordingSink sink(kFrames);
  std::vector<WorldExtractor*> extractors;
  // Slower than the source: back-pressure must hold it.
  auto pipeline = world.MakePipeline(Lossless(GetParam()), &source, &sink, 1ms, &extractors);
  RunToEnd(*pipeline);
  ASSERT_EQ(sink.records().size(), static_cast<std::size_t>(kFrames));
  int guided = 0;
  for (int i = 0; i < kFrames; ++i) {
    const Record& r = sink.records()[static_cast<std::size_t>(i)];
    EXPECT_EQ(r.number, static_cast<std::uint64_t>(i));
    EXPECT_EQ(r.sequence, static_cast<std::uint64_t>(i));
    ASSERT_EQ(r.verdict, PoseVerdict::kOk) << "frame " << i;
    EXPECT_THAT(r.pose, testing::IsNearPose(WorldPose(i / kFps), 1e-6, 1e-6)) << "frame " << i;
    guided += r.mode == MatchingMode::kGuided;
  }
  EXPECT_EQ(sink.records()[0].mode, MatchingMode::kGlobal);
  EXPECT_EQ(guided, kFrames - 1);  // the prediction carries tracking from the second frame on
  const PipelineCounters counters = pipeline->Counters();
  for (const StageCounters& stage : counters.stages) {
    EXPECT_EQ(stage.processed, static_cast<std::uint64_t>(kFrames));
    EXPECT_EQ(stage.dropped, 0u);
  }
  // Frames in turn: every worker did its share.
  for (std::size_t w = 0; w < extractors.size(); ++w) {
    const int share = kFrames / GetParam() + (static_cast<int>(w) < kFrames % GetParam());
    EXPECT_EQ(extractors[w]->calls(), share) << "worker " << w;
  }
}

INSTANTIATE_TEST_SUITE_P(Pipeline, LosslessWorkers, ::testing::Values(1, 2, 3),
                         ::testing::PrintToStringParamName());

class NewestWinsWorkers : public ::testing::TestWithParam<int> {};

TEST_P(NewestWinsWorkers, DropCountAndBoundLatency) {
  World world;
  constexpr int kFrames = 200;
  WorldSource source(kFrames, kFps, 1ms);  // 1000 fps: far faster than extraction
  RecordingSink sink(kFrames);
  PipelineOptions options;
  options.policy = DropPolicy::kNewestWins;
  options.queue_capacity = 2;
  options.extract_workers = GetParam();
  auto pipeline = world.MakePipeline(options, &source, &sink, 4ms);
  RunToEnd(*pipeline);
  const std::vector<Record>& records = sink.records();
  ASSERT_FALSE(records.empty());
  const PipelineCounters counters = pipeline->Counters();
  std::uint64_t dropped = 0;
  for (const StageCounters& stage : counters.stages) dropped += stage.dropped;
  EXPECT_GT(dropped, 0u);
  EXPECT_EQ(counters.stages[0].processed, static_cast<std::uint64_t>(kFrames));
  EXPECT_EQ(records.size() + dropped, static_cast<std::size_t>(kFrames));
  EXPECT_EQ(records.back().sequence, static_cast<std::uint64_t>(kFrames - 1))
      << "the newest frame must win";
  for (std::size_t i = 1; i < records.size(); ++i) {
    EXPECT_GT(records[i].sequence, records[i - 1].sequence);
  }
  // Bounded latency: after the first frames (global matching), no frame waits longer than a few
  // times one pass through the stages, however long the run. Without dropping, the last frame
  // would wait for all the others (~200 passes). Relative to the measured stage times, so that
  // slow builds (sanitizers) hold the same bound.
  const auto per_frame_ms = [&](Stage stage) {
    const StageCounters& c = counters.stages[static_cast<int>(stage)];
    return c.busy_ms / static_cast<double>(std::max<std::uint64_t>(c.processed, 1));
  };
  const double pass_ms = per_frame_ms(Stage::kExtract) + per_frame_ms(Stage::kLocate);
  double worst_ms = 0;
  for (std::size_t i = std::min<std::size_t>(5, records.size()); i < records.size(); ++i) {
    worst_ms = std::max(worst_ms, static_cast<double>(records[i].latency_ns) * 1e-6);
  }
  EXPECT_LT(worst_ms, 4 * (options.queue_capacity + 1) * pass_ms + 20)
      << "latency grew: one pass through the stages takes " << pass_ms << " ms";
}

INSTANTIATE_TEST_SUITE_P(Pipeline, NewestWinsWorkers, ::testing::Values(1, 2),
                         ::testing::PrintToStringParamName());

// Under newest-wins a worker stuck on one frame costs that frame only: the other worker goes
// on, poses keep coming in order, and the late frame is dropped, not published out of order.
// The frame held is the first after tracking has begun, so that slow builds test the same. A
// small map keeps global matching short in slow builds: with 800 points ThreadSanitizer took
// ~4 s per global match, so each frame it located came more than the motion model's gap after
// the last, was matched globally again, and 40 poses took longer than the test's patience.
TEST(Pipeline, NewestWinsGoesOnWhileOneWorkerIsStuck) {
  World world;
  world.map = MakeWorldMap(200, 7, Eigen::Vector3d::Zero());
  constexpr int kFrames = 100000;  // far more than the test needs: it stops the pipeline
  WorldSource source(kFrames, kFps, std::chrono::microseconds(static_cast<int>(1e6 / kFps)));
  RecordingSink sink(kFrames);
  PipelineOptions options;
  options.policy = DropPolicy::kNewestWins;
  options.extract_workers = 2;
  std::atomic<bool> release{false}, blocked{false};
  std::atomic<std::int64_t> stuck{-1};
  options.before_stage = [&](Stage stage, const Frame& frame) {
    if (stage != Stage::kExtract || sink.count() < 5) return;
    std::int64_t none = -1;
    if (!stuck.compare_exchange_strong(none, static_cast<std::int64_t>(frame.number))) return;
    blocked.store(true);
    while (!release.load()) std::this_thread::sleep_for(1ms);
  };
  auto pipeline = world.MakePipeline(options, &source, &sink);
  pipeline->Start();
  while (!blocked.load()) std::this_thread::sleep_for(1ms);
  const std::size_t at_block = sink.count();
  const auto deadline = std::chrono::steady_clock::now() + 120s;
  while (sink.count() < at_block + 40 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(1ms);
  }
  EXPECT_GE(sink.count(), at_block + 40) << "poses stopped while one worker was stuck";
  release.store(true);
  std::this_thread::sleep_for(50ms);  // the held frame reaches locate, late
  pipeline->Stop();
  const std::vector<Record>& records = sink.records();
  for (std::size_t i = 1; i < records.size(); ++i) {
    ASSERT_GT(records[i].number, records[i - 1].number) << "published out of order";
  }
  const auto held = static_cast<std::uint64_t>(stuck.load());
  for (const Record& r : records) EXPECT_NE(r.number, held) << "the stale frame was published";
  const PipelineCounters counters = pipeline->Counters();
  EXPECT_GE(counters.stages[static_cast<int>(Stage::kLocate)].dropped, 1u);
}

// A lossless stop drops the frames no stage has begun instead of draining them: with two slow
// workers and full queues, the stop costs each worker's current frame, and every frame captured
// is either published or counted as a drop.
TEST(Pipeline, AStopDropsTheFramesNoStageHasBegun) {
  World world;
  constexpr int kFrames = 1000;
  WorldSource source(kFrames, kFps);  // as fast as the pipeline takes them
  RecordingSink sink(kFrames);
  PipelineOptions options;
  options.policy = DropPolicy::kLossless;
  options.extract_workers = 2;
  options.queue_capacity = 4;
  auto pipeline = world.MakePipeline(options, &source, &sink, 20ms);
  pipeline->Start();
  while (sink.count() < 3) std::this_thread::sleep_for(1ms);
  const std::uint64_t extracted_before =
      pipeline->Counters().stages[static_cast<int>(Stage::kExtract)].processed;
  pipeline->Stop();
  const PipelineCounters counters = pipeline->Counters();
  const std::uint64_t captured = counters.stages[static_cast<int>(Stage::kCapture)].processed;
  std::uint64_t dropped = 0;
  for (const StageCounters& stage : counters.stages) dropped += stage.dropped;
  EXPECT_EQ(sink.records().size() + dropped, captured);
  EXPECT_GT(counters.stages[static_cast<int>(Stage::kExtract)].dropped, 0u)
      << "the queued frames were drained";
  // Each worker finishes at most the frame it had begun, and one it may have begun meanwhile.
  EXPECT_LE(counters.stages[static_cast<int>(Stage::kExtract)].processed,
            extracted_before + 2u * static_cast<std::uint64_t>(options.extract_workers));
  for (std::size_t i = 1; i < sink.records().size(); ++i) {
    EXPECT_EQ(sink.records()[i].number, sink.records()[i - 1].number + 1) << "a gap mid-run";
  }
}

TEST(Pipeline, ReportsTheStageThatStalls) {
  World world;
  WorldSource source(40, kFps);
  RecordingSink sink(40);
  PipelineOptions options;
  options.policy = DropPolicy::kLossless;
  options.stall_timeout_ms = 100;
  std::atomic<bool> release{false}, blocked{false};
  std::atomic<std::int64_t> blocked_at_ns{0};
  options.before_stage = [&](Stage stage, const Frame& frame) {
    if (stage == Stage::kExtract && frame.number == 10) {
      blocked_at_ns.store(MonotonicNs());
      blocked.store(true);
      while (!release.load()) std::this_thread::sleep_for(1ms);
    }
  };
  auto pipeline = world.MakePipeline(options, &source, &sink);
  pipeline->Start();
  while (!blocked.load()) std::this_thread::sleep_for(1ms);
  // Not stalled when the block began, whenever this thread gets to look (a loaded machine may
  // run it late); stalled once the timeout has passed in real time.
  EXPECT_FALSE(pipeline->Stalled(blocked_at_ns.load()).has_value());
  std::this_thread::sleep_for(250ms);
  const std::optional<Stage> stalled = pipeline->Stalled(MonotonicNs());
  ASSERT_TRUE(stalled.has_value());
  EXPECT_EQ(*stalled, Stage::kExtract);
  release.store(true);
  while (!pipeline->Finished()) std::this_thread::sleep_for(2ms);
  EXPECT_FALSE(pipeline->Stalled(MonotonicNs()).has_value());
  pipeline->Stop();
  EXPECT_EQ(sink.records().size(), 40u);
}

// A new map is swapped in between two frames: none is lost, each is located wholly on one map.
TEST(Pipeline, SwapsTheMapBetweenFramesWithoutLosingOne) {
  World world;
  constexpr int kFrames = 150;
  WorldSource source(kFrames, kFps, 3ms);
  RecordingSink sink(kFrames);
  PipelineOptions options;
  options.policy = DropPolicy::kLossless;
  auto pipeline = world.MakePipeline(options, &source, &sink);
  // The new map is the same world moved 1 m along x, so poses on it are told apart.
  const Eigen::Vector3d offset(1, 0, 0);
  auto moved = std::make_shared<KeypointMap>(*world.map);
  for (Eigen::Vector3d& p : moved->positions) p += offset;
  auto next = world.MakeLocalizer(moved);
  pipeline->Start();
  while (sink.count() < 50) std::this_thread::sleep_for(1ms);
  auto swap = std::make_unique<LocateStage::LocalizerSwap>();
  swap->localizer = std::move(next);
  swap->generation = 7;
  ASSERT_EQ(pipeline->locate().OfferLocalizer(std::move(swap)), nullptr);
  while (!pipeline->Finished()) std::this_thread::sleep_for(2ms);
  pipeline->Stop();
  EXPECT_EQ(pipeline->locate().swaps(), 1u);
  EXPECT_NE(pipeline->locate().TakeRetired(), nullptr);
  ASSERT_EQ(sink.records().size(), static_cast<std::size_t>(kFrames));
  int before = 0, after = 0;
  for (int i = 0; i < kFrames; ++i) {
    const Record& r = sink.records()[static_cast<std::size_t>(i)];
    ASSERT_EQ(r.verdict, PoseVerdict::kOk) << "frame " << i;
    const Rigid3 truth = WorldPose(i / kFps);
    // On the moved map the world point X + offset is seen where X was: pose * T(-offset).
    const Rigid3 moved_truth = truth * Rigid3{Eigen::Quaterniond::Identity(), -offset};
    if (PoseError(r.pose, truth) < 1e-6) {
      ASSERT_EQ(after, 0) << "frame " << i << " went back to the old map";
      ++before;
    } else {
      ASSERT_LT(PoseError(r.pose, moved_truth), 1e-6) << "frame " << i << " is on neither map";
      ++after;
    }
  }
  EXPECT_GE(before, 50);
  EXPECT_GT(after, 0);
}

// A map swap on the locate thread: a newer offer replaces a pending one (handed back to the
// caller), the stage takes no second swap until the replaced localizer has been collected, and
// the frames that swap free nothing.
TEST(LocateStage, SwapsFreeNothingAndANewerOfferReplacesAPendingOne) {
  World world;
  LocateStage stage(world.MakeLocalizer(world.map), WorldCamera(), TrackingOptions{});
  WorldExtractor extractor(world.map, kFps);
  FramePool pool(1, 640, 480, 2048);
  Frame* frame = pool.Acquire();
  int number = 0;
  // Locates the next frame; returns how many frees the locate thread (this one) made.
  auto locate = [&] {
    testing::StampFrameNumber(&frame->gray, static_cast<std::uint32_t>(number));
    frame->stamp.source_time_s = number / kFps;
    ++number;
    extractor.Extract(frame->gray, &frame->features);
    const std::uint64_t before = testing::ThreadFreeCount();
    stage.Process(frame);
    return testing::ThreadFreeCount() - before;
  };
  auto offer = [&](std::uint64_t generation) {
    auto swap = std::make_unique<LocateStage::LocalizerSwap>();
    swap->localizer = world.MakeLocalizer(world.map);
    swap->localizer->Reserve(2048, WorldCamera());  // as the daemon's loader does
    swap->generation = generation;
    return stage.OfferLocalizer(std::move(swap));
  };
  for (int i = 0; i < 5; ++i) locate();  // warm: the buffers have their size
  EXPECT_EQ(offer(1), nullptr);
  const std::unique_ptr<LocateStage::LocalizerSwap> replaced = offer(2);
  ASSERT_NE(replaced, nullptr) << "a newer offer must hand back the pending one";
  EXPECT_EQ(replaced->generation, 1u);
  EXPECT_EQ(stage.active_generation(), 0u);
  EXPECT_EQ(locate(), 0u) << "the swapping frame freed memory on the locate thread";
  EXPECT_EQ(stage.active_generation(), 2u);
  EXPECT_EQ(frame->result.pose.verdict, PoseVerdict::kOk);
  // The replaced localizer is not collected yet: a third map waits.
  EXPECT_EQ(offer(3), nullptr);
  EXPECT_EQ(locate(), 0u);
  EXPECT_EQ(stage.active_generation(), 2u) << "swapped before the last one was collected";
  const std::unique_ptr<LocateStage::LocalizerSwap> retired = stage.TakeRetired();
  ASSERT_NE(retired, nullptr);
  ASSERT_NE(retired->localizer, nullptr) << "the retired swap carries the old localizer out";
  EXPECT_EQ(locate(), 0u);
  EXPECT_EQ(stage.active_generation(), 3u);
  EXPECT_EQ(stage.swaps(), 2u);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(locate(), 0u) << "frame " << number;
  EXPECT_EQ(frame->result.pose.verdict, PoseVerdict::kOk);
  pool.Release(frame);
}

// A repeated structure: the same points twice, 20 m apart. Global matching finds two equal
// candidates for every keypoint and the ratio test rejects them all.
std::shared_ptr<KeypointMap> Doubled(const KeypointMap& one) {
  auto doubled = std::make_shared<KeypointMap>(one);
  for (std::size_t i = 0; i < one.size(); ++i) {
    doubled->positions.push_back(one.positions[i] + Eigen::Vector3d(20, 0, 0));
    doubled->normals.push_back(one.normals[i]);
    doubled->num_visible.push_back(one.num_visible[i]);
    doubled->num_detected.push_back(one.num_detected[i]);
    doubled->observation_offsets.push_back(0);
  }
  doubled->descriptors.insert(doubled->descriptors.end(), one.descriptors.begin(),
                              one.descriptors.end());
  doubled->descriptor_offsets.clear();
  for (std::size_t i = 0; i <= doubled->size(); ++i) {
    doubled->descriptor_offsets.push_back(static_cast<std::uint32_t>(i));
  }
  return doubled;
}

// An initial pose near the truth (RViz's "2D Pose Estimate") makes matching guided, near one
// copy only.
TEST(LocateStage, AnInitialPoseLocalizesWhatGlobalMatchingCannot) {
  World world;
  LocateStage stage(world.MakeLocalizer(Doubled(*world.map)), WorldCamera(), TrackingOptions{});
  WorldExtractor extractor(world.map, kFps);  // sees the first copy
  FramePool pool(1, 640, 480, 2048);
  Frame* frame = pool.Acquire();
  auto locate = [&](int number) {
    testing::StampFrameNumber(&frame->gray, static_cast<std::uint32_t>(number));
    frame->stamp.source_time_s = number / kFps;
    extractor.Extract(frame->gray, &frame->features);
    stage.Process(frame);
    return frame->result;
  };
  for (int number = 0; number < 5; ++number) {
    EXPECT_EQ(locate(number).pose.verdict, PoseVerdict::kLost) << "frame " << number;
  }
  // 5 cm and about a degree off the truth.
  const Rigid3 truth = WorldPose(5 / kFps);
  const Rigid3 nudge{Eigen::Quaterniond(Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitY())),
                     {0.05, 0, 0}};
  stage.OfferPrior(nudge * truth);
  const LocalizationResult with_prior = locate(5);
  EXPECT_EQ(stage.priors_used(), 1u);
  ASSERT_EQ(with_prior.pose.verdict, PoseVerdict::kOk);
  EXPECT_EQ(with_prior.mode, MatchingMode::kGuided);
  EXPECT_LT(PoseError(with_prior.pose.cam_from_world, truth), 1e-6);
  for (int number = 6; number < 12; ++number) {  // tracking goes on from there
    const LocalizationResult r = locate(number);
    EXPECT_EQ(r.pose.verdict, PoseVerdict::kOk) << "frame " << number;
    EXPECT_LT(PoseError(r.pose.cam_from_world, WorldPose(number / kFps)), 1e-6);
  }
  EXPECT_EQ(stage.priors_used(), 1u) << "a prior is used once";
  pool.Release(frame);
}

// Lost frames keep the track (a fast turn that blurred two frames): the next frame is matched
// near the track's extrapolation across the gap, which finds it even where global matching
// cannot (the repeated structure); with tracking.recovery_window_px 0 it is matched globally,
// and stays lost.
TEST(LocateStage, AfterLostFramesTheTracksExtrapolationFindsTheNextOne) {
  World world;
  for (const double recovery_px : {60.0, 0.0}) {
    SCOPED_TRACE(recovery_px);
    TrackingOptions tracking;
    tracking.recovery_window_px = recovery_px;
    LocateStage stage(world.MakeLocalizer(Doubled(*world.map)), WorldCamera(), tracking);
    WorldExtractor extractor(world.map, kFps);
    FramePool pool(1, 640, 480, 2048);
    Frame* frame = pool.Acquire();
    auto locate = [&](int number, bool blurred) {
      testing::StampFrameNumber(&frame->gray, static_cast<std::uint32_t>(number));
      frame->stamp.source_time_s = number / kFps;
      extractor.Extract(frame->gray, &frame->features);
      if (blurred) frame->features.Clear();  // no keypoint survived the blur
      stage.Process(frame);
      return frame->result;
    };
    stage.OfferPrior(WorldPose(0));
    for (int number = 0; number < 4; ++number) {
      ASSERT_EQ(locate(number, false).pose.verdict, PoseVerdict::kOk) << "frame " << number;
    }
    EXPECT_EQ(locate(4, true).pose.verdict, PoseVerdict::kLost);
    EXPECT_EQ(locate(5, true).pose.verdict, PoseVerdict::kLost);
    const LocalizationResult after = locate(6, false);
    if (recovery_px > 0) {
      ASSERT_EQ(after.pose.verdict, PoseVerdict::kOk);
      EXPECT_EQ(after.mode, MatchingMode::kGuided);
      EXPECT_LT(PoseError(after.pose.cam_from_world, WorldPose(6 / kFps)), 1e-6);
    } else {
      EXPECT_EQ(after.pose.verdict, PoseVerdict::kLost);
      EXPECT_EQ(after.mode, MatchingMode::kGlobal);
    }
    pool.Release(frame);
  }
}

// The hot path: once tracking, no thread of the pipeline allocates (source, extraction stand-in,
// guided matching, pose, sink).
// A fisheye's keypoints go through its model (unprojection and Jacobian) and the map through
// its projection, allocation-free too.
TEST(Pipeline, SteadyStateAllocatesNothing) {
  for (const World& world : {World{}, FisheyeWorld()}) {
    SCOPED_TRACE(std::string(CameraModelName(world.camera.model)));
    constexpr int kFrames = 160;
    WorldSource source(kFrames, kFps);
    RecordingSink sink(kFrames);
    auto pipeline = world.MakePipeline(Lossless(), &source, &sink);
    RunToEnd(*pipeline);
    ASSERT_EQ(sink.records().size(), static_cast<std::size_t>(kFrames));
    const std::uint64_t at40 = sink.records()[40].allocations;
    const std::uint64_t at150 = sink.records()[150].allocations;
    EXPECT_EQ(at150 - at40, 0u) << "allocations in 110 steady-state frames: " << at150 - at40;
    // And it tracks: the last frames' poses are the world's.
    for (int f = kFrames - 10; f < kFrames; ++f) {
      const auto& r = sink.records()[static_cast<std::size_t>(f)];
      EXPECT_NE(r.verdict, PoseVerdict::kLost) << f;
      EXPECT_LT(PoseError(r.pose, WorldPose(static_cast<double>(r.number) / kFps)), 1e-3) << f;
    }
  }
}

// The counter the allocation test relies on does see allocations.
TEST(AllocationCounter, CountsOperatorNew) {
  const std::uint64_t before = testing::AllocationCount();
  auto value = std::make_unique<std::vector<int>>(100);
  EXPECT_GE(testing::AllocationCount(), before + 2);
}

TEST(PipelineOptions, CheckNamesTheField) {
  PipelineOptions options;
  options.queue_capacity = 0;
  try {
    options.Check();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("queue_capacity must be"), std::string::npos);
  }
  options = PipelineOptions{};
  options.extract_workers = 0;
  EXPECT_THROW(options.Check(), InputError);
}

TEST(Pipeline, NeedsOneExtractStagePerWorker) {
  World world;
  WorldSource source(10, kFps);
  RecordingSink sink(10);
  PipelineOptions options;
  options.extract_workers = 3;
  std::vector<std::unique_ptr<ExtractStage>> stages;
  stages.push_back(
      std::make_unique<ExtractStage>(std::make_unique<WorldExtractor>(world.map, kFps)));
  EXPECT_THROW(Pipeline(options, &source, std::move(stages),
                        std::make_unique<LocateStage>(world.MakeLocalizer(world.map), WorldCamera(),
                                                      TrackingOptions{}),
                        &sink),
               InputError);
}

TEST(MotionModel, ConstantVelocityPredictsASmoothPath) {
  MotionModel model(TrackingOptions{});
  EXPECT_FALSE(model.Predict(0).has_value());
  const double dt = 1 / kFps;
  for (int i = 0; i < 3; ++i) {
    const Rigid3 pose = WorldPose(i * dt);
    model.Update(i * dt, &pose);
  }
  const std::optional<Rigid3> predicted = model.Predict(3 * dt);
  ASSERT_TRUE(predicted.has_value());
  const Rigid3 truth = WorldPose(3 * dt);
  const Rigid3 last = WorldPose(2 * dt);
  EXPECT_LT(PoseError(*predicted, truth), 0.2 * PoseError(last, truth));
  // A lost frame keeps the track: the extrapolation across the gap beats the last pose.
  model.Update(4 * dt, nullptr);
  EXPECT_EQ(model.lost(), 1);
  const std::optional<Rigid3> across = model.Predict(5 * dt);
  ASSERT_TRUE(across.has_value());
  EXPECT_LT(PoseError(*across, WorldPose(5 * dt)), 0.5 * PoseError(last, WorldPose(5 * dt)));
  const Rigid3 pose = WorldPose(6 * dt);
  model.Update(6 * dt, &pose);
  EXPECT_EQ(model.lost(), 0);
  EXPECT_FALSE(model.Predict(6 * dt + 1.0).has_value()) << "no prediction across a long gap";
}

}  // namespace
}  // namespace sextant
