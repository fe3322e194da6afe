#include "daemon.h"

#include <fmt/format.h>
#include <signal.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <limits>
#include <memory>
#include <optional>

#include "dds_sink.h"
#include "map_loader.h"
#include "map_swapper.h"
#include "notifier.h"
#include "rig_tracker.h"
#include "sextant/core/clock.h"
#include "sextant/core/error.h"
#include "sextant/dds/participant.h"
#include "sextant/dds/publisher.h"
#include "sextant/dds/topics.h"
#include "sextant/features/extractor.h"
#include "sextant/localize/frame_camera.h"
#include "source.h"
#include "stall_hook.h"
#include "status_report.h"
#include "stop_guard.h"

namespace sextant::daemon {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsBetween(Clock::time_point from, Clock::time_point to) {
  return std::chrono::duration<double>(to - from).count();
}

// One camera: its source, pipeline, DDS writers and reports. The daemon's main thread drives
// it; its pipeline's threads are its own, so that one camera's stall or loss leaves the others
// running.
LocalizerOptions LocalizerOptionsFor(const DaemonConfig& config, const KeypointMap& map) {
  LocalizerOptions options = config.localizer;
  if (config.extractor_from_map) {
    options.extractor = TrackerExtractorOptions(map.extractor);
    options.extractor.max_features = config.localizer.extractor.max_features;
    if (config.first_octave_given) {
      options.extractor.sextant_sift.first_octave =
          config.localizer.extractor.sextant_sift.first_octave;
    }
  }
  return options;
}

// A rig camera's pipeline ends here: the rig publishes its poses.
class DiscardSink : public PoseSink {
 public:
  void Publish(const Frame&) noexcept override {}
};

class CameraTracker {
 public:
  CameraTracker(const DaemonConfig& config, const CameraConfig& camera,
                std::shared_ptr<dds::Participant> participant)
      : config_(config),
        camera_(camera),
        pipeline_options_(PipelineFor(config, camera)),
        status_(config, camera.name) {
    publisher_ =
        dds::Publisher::Create(PublisherOptionsFor(config, camera), std::move(participant));
    const std::string& name = camera.name;
    spdlog::info("DDS domain {}: publishing rt/{}/pose, rt/{}/pose_cov, {}/camera_pose, {}/status",
                 config.dds.domain, name, name, name, name);
  }

  void OpenSource() {
    source_ = daemon::OpenSource(camera_, pipeline_options_.policy);
    spdlog::info("{}source: {}", Prefix(), source_->Describe());
  }

  // This camera's localizer for a freshly read map (on the loader's thread), sized for its
  // frames.
  std::unique_ptr<Localizer> BuildLocalizer(const std::shared_ptr<const KeypointMap>& map,
                                            Camera* camera) const {
    *camera = FrameCamera(*map, camera_.intrinsics ? &*camera_.intrinsics : nullptr,
                          source_->width(), source_->height());
    auto localizer = std::make_unique<Localizer>(map, LocalizerOptionsFor(config_, *map));
    localizer->Reserve(static_cast<std::size_t>(config_.pipeline.max_keypoints), *camera);
    return localizer;
  }

  // The pipeline, made for the first map (not started). Returns its locate stage. In a rig the
  // rig publishes the camera's poses (from the body's): its own sink then keeps nothing.
  LocateStage* MakePipeline(const KeypointMap& map, std::unique_ptr<Localizer> localizer,
                            const Camera& camera) {
    if (config_.rig) {
      sink_ = std::make_unique<DiscardSink>();
    } else {
      auto dds = std::make_unique<DdsSink>(publisher_.get());
      dds_sink_ = dds.get();
      sink_ = std::move(dds);
    }
    PipelineOptions options = pipeline_options_;
    options.before_stage = StallHookFromEnvironment();
    const LocalizerOptions localizer_options = LocalizerOptionsFor(config_, map);
    auto locate = std::make_unique<LocateStage>(std::move(localizer), camera, config_.tracking);
    LocateStage* stage = locate.get();
    pipeline_ = std::make_unique<Pipeline>(
        options, source_.get(),
        MakeExtractStages(localizer_options.extractor, options.extract_workers,
                          options.extract_threads),
        std::move(locate), sink_.get());
    return stage;
  }

  void Start() {
    pipeline_->Start();
    spdlog::info("{}tracking started ({} policy, {} extract worker(s) of {} thread(s))", Prefix(),
                 pipeline_options_.policy == DropPolicy::kLossless ? "lossless" : "newest-wins",
                 pipeline_options_.extract_workers, pipeline_options_.extract_threads);
  }

  // The map in use, for RViz and the view under the moving camera (latched).
  void PublishMapPoints(const KeypointMap& map) {
    if (!config_.dds.publish_map_points) return;
    if (publisher_->PublishMapPoints(map.positions)) {
      spdlog::info("published the map's {} keypoints on {}", map.size(),
                   dds::MapPointsTopic(camera_.name));
    }
  }

  // An initial pose from rt/initialpose guides the next frame's matching. One that comes before
  // the pipeline waits for it.
  void TakeInitialPose() {
    dds::InitialPose pose;
    if (publisher_->TakeInitialPose(&pose)) pending_prior_ = pose.world_from_cam.Inverse();
    if (pending_prior_ && pipeline_) {
      pipeline_->locate().OfferPrior(*pending_prior_);
      pending_prior_.reset();
      message_ = "initial pose received: the next frame is matched near it";
      spdlog::info("{}{}", Prefix(), message_);
    }
  }

  void ReadLast() {
    if (dds_sink_ != nullptr) dds_sink_->last().TakeNewest(&last_);
    if (rig_last_ != nullptr) rig_last_->TakeNewest(&last_);
  }
  // In a rig: the camera's frames as the rig published them.
  void FollowRig(LatestValue<LastFrame>* last) { rig_last_ = last; }
  LocateStage& locate() { return pipeline_->locate(); }

  std::optional<Stage> Stalled() const {
    return pipeline_ ? pipeline_->Stalled(MonotonicNs()) : std::nullopt;
  }
  bool Finished() const { return pipeline_ && pipeline_->Finished(); }

  // The status and diagnostics of one period; returns the systemd STATUS part.
  std::string Report(const StatusInputs& shared, std::optional<Stage> stalled) {
    const StatusInputs in = Inputs(shared, stalled);
    const std::string state = status_.State(in);
    publisher_->PublishStatus(status_.Status(state, in, Clock::now()));
    if (config_.dds.publish_diagnostics)
      publisher_->PublishDiagnostics(status_.Diagnostics(state, in));
    return fmt::format("{}{} {:.1f} fps, {} poses",
                       config_.cameras.size() > 1 ? camera_.name + " " : "", state, status_.fps(),
                       last_.published);
  }

  // A state of the daemon's own (starting, stopping) rather than of the tracking.
  void PublishStatus(const std::string& state, const StatusInputs& shared) {
    publisher_->PublishStatus(status_.Status(state, Inputs(shared, std::nullopt), Clock::now()));
  }

  void StopPipeline() {
    if (!pipeline_) return;
    pipeline_->Stop();
    ReadLast();
  }

  void LogSummary(double seconds) const {
    if (!pipeline_) return;
    const PipelineCounters c = pipeline_->Counters();
    spdlog::info(
        "{}stopped after {:.1f} s: {} frames captured, {} poses published ({} tracked: {} ok, {} "
        "weak; {} lost), drops capture {} extract {} locate {} publish {}, {} frames skipped "
        "by the source",
        Prefix(), seconds, c.stages[0].processed, last_.published, last_.ok + last_.weak, last_.ok,
        last_.weak, last_.published - last_.ok - last_.weak, c.stages[0].dropped,
        c.stages[1].dropped, c.stages[2].dropped, c.stages[3].dropped, c.read_skipped);
    if (dds_sink_ != nullptr && dds_sink_->failures() > 0) {
      spdlog::warn("{}{} pose samples refused by DDS", Prefix(), dds_sink_->failures());
    }
  }

  // Deletes the pipeline, then the DDS writers (the participant goes with the last camera).
  void DeletePipeline() { pipeline_.reset(); }
  void DeletePublisher() { publisher_.reset(); }

  dds::Publisher& publisher() { return *publisher_; }
  const Pipeline* pipeline() const { return pipeline_.get(); }
  const LastFrame& last() const { return last_; }
  const std::string& name() const { return camera_.name; }
  bool exit_at_end() const { return camera_.exit_at_end; }
  void SetMessage(const std::string& message) { message_ = message; }

 private:
  std::string Prefix() const { return config_.cameras.size() > 1 ? camera_.name + ": " : ""; }

  StatusInputs Inputs(const StatusInputs& shared, std::optional<Stage> stalled) const {
    StatusInputs in = shared;
    in.stalled = stalled;
    if (source_) {
      in.source_state = source_->state();
      in.source = source_->Describe();
      in.source_error = source_->last_error();
    }
    in.last = last_;
    if (pipeline_) in.counters = pipeline_->Counters();
    in.message = message_;
    if (config_.dds.read_initial_pose || !config_.dds.tf.odom_frame.empty()) {
      in.inputs = publisher_->input_counters();
    }
    if (!config_.dds.tf.odom_frame.empty()) {
      in.odometry_received = publisher_->odometry_received();
      in.tf_skipped = publisher_->tf_skipped();
    }
    return in;
  }

  const DaemonConfig& config_;
  const CameraConfig& camera_;
  const PipelineOptions pipeline_options_;
  StatusReporter status_;
  std::unique_ptr<dds::Publisher> publisher_;
  std::unique_ptr<FrameSource> source_;
  std::unique_ptr<PoseSink> sink_;
  DdsSink* dds_sink_ = nullptr;                 // sink_, alone
  LatestValue<LastFrame>* rig_last_ = nullptr;  // in a rig
  std::unique_ptr<Pipeline> pipeline_;
  std::optional<Rigid3> pending_prior_;  // an initial pose that came before the pipeline
  LastFrame last_;
  std::string message_;
};

class Daemon {
 public:
  Daemon(const DaemonConfig& config, Notifier* notifier) : config_(config), service_(notifier) {}

  int Run() {
    start_ = Clock::now();
    // Every thread started from here on inherits the blocked set: the signals wait for the main
    // loop's sigtimedwait, never interrupt a stage or the map loader.
    sigemptyset(&signals_);
    for (int s : {SIGTERM, SIGINT, SIGHUP}) sigaddset(&signals_, s);
    pthread_sigmask(SIG_BLOCK, &signals_, nullptr);

    // One participant for every camera: one discovery, one set of sockets.
    dds::ParticipantOptions participant;
    participant.domain = config_.dds.domain;
    participant.profiles = config_.dds.profiles;
    participant.allow_lan = config_.dds.allow_lan;
    participant.enclave = config_.dds.enclave;
    participant.discovery_server = config_.dds.discovery_server;
    participant.name = "sextant/" + config_.cameras.front().name;
    {
      const std::shared_ptr<dds::Participant> shared = dds::Participant::Create(participant);
      for (const CameraConfig& camera : config_.cameras) {
        cameras_.push_back(std::make_unique<CameraTracker>(config_, camera, shared));
      }
      if (config_.rig) {
        rig_publisher_ = dds::Publisher::Create(RigPublisherOptions(config_), shared);
        const std::string& name = config_.rig->name;
        spdlog::info(
            "rig {} of {} cameras: publishing rt/{}/pose, rt/{}/pose_cov, {}/camera_pose, "
            "{}/status and TF {} -> {}",
            name, config_.cameras.size(), name, name, name, name, config_.dds.frame_id,
            config_.dds.tf.odom_frame.empty() ? config_.dds.tf.base_frame
                                              : config_.dds.tf.odom_frame);
      }
    }
    startup_.dds = Clock::now();
    for (auto& camera : cameras_) camera->OpenSource();
    startup_.source = Clock::now();
    // The loader's thread builds each map's localizers, one per camera, on the one map.
    loader_ = std::make_unique<MapLoader>(
        config_.map, cameras_.size(),
        [this](const std::shared_ptr<const KeypointMap>& map, std::size_t index, Camera* camera) {
          return cameras_[index]->BuildLocalizer(map, camera);
        });
    spdlog::info("loading the map {}", config_.map.string());
    loader_->Request();
    PublishStatus("starting");
    return Stop(Loop());
  }

 private:
  // Until a stop signal, the end of every replay (exit_at_end) or a first map that cannot be
  // loaded; returns the exit code. Every pass takes at most ~50 ms in every phase, so that the
  // status keeps its period, the watchdog its pings and the signals their answer.
  int Loop() {
    const auto status_period = std::chrono::milliseconds(config_.status_period_ms);
    auto next_status = Clock::now() + status_period;
    while (true) {
      timespec wait{0, 50'000'000};
      siginfo_t info;
      const int signal = sigtimedwait(&signals_, &info, &wait);
      if (signal == SIGTERM || signal == SIGINT) {
        spdlog::info("{}: stopping", signal == SIGTERM ? "SIGTERM" : "SIGINT");
        return 0;
      }
      if (signal == SIGHUP) {
        spdlog::info("SIGHUP: reloading the map {}", config_.map.string());
        service_.OnReloadRequested();
        loader_->Request();
      }
      if (std::optional<MapLoader::Result> result = loader_->Take()) {
        if (!swapper_) {
          if (!StartPipelines(std::move(*result))) return 1;
        } else {
          SetMessage(swapper_->Offer(std::move(*result)));
        }
        if (!loader_->busy()) service_.OnLoaderIdle();
      }
      if (phase_ == Phase::kWaitingForReaders) MaybeStartTracking();
      if (swapper_) {
        std::string message;
        if (std::shared_ptr<const KeypointMap> in_use = swapper_->Follow(&message)) {
          SetMessage(message);
          PublishMapPoints(*in_use);
        }
      }
      std::uint64_t published = 0;
      TakeRigInitialPose();
      for (auto& camera : cameras_) {
        camera->TakeInitialPose();
        camera->ReadLast();
        published += camera->last().published;
      }
      if (service_.OnPublished(published)) LogStartup();
      const auto now = Clock::now();
      std::vector<std::optional<Stage>> stalled;
      for (const auto& camera : cameras_) stalled.push_back(camera->Stalled());
      // systemd restarts the daemon only when no camera is left working: one camera stuck in its
      // driver must not take the others down with it (its state says "stalled").
      service_.Tick(now, std::all_of(stalled.begin(), stalled.end(),
                                     [](const auto& stage) { return stage.has_value(); }));
      if (now >= next_status) {
        Report(stalled);
        next_status = now + status_period;
      }
      if (phase_ == Phase::kRunning && EveryReplayEnded()) {
        spdlog::info("the replay ended");
        return 0;
      }
    }
  }

  bool EveryReplayEnded() const {
    return std::all_of(cameras_.begin(), cameras_.end(), [](const auto& camera) {
      return camera->exit_at_end() && camera->Finished();
    });
  }

  // The first map: every camera's pipeline is made for it. False when it cannot be used.
  bool StartPipelines(MapLoader::Result result) {
    if (result.localizers.empty()) {
      spdlog::error("{}", result.error);
      return false;
    }
    const KeypointMap& map = *result.loaded.map;
    spdlog::info("map {}: {} keypoints, extractor {} (id {}), loaded in {:.2f} s",
                 config_.map.string(), map.size(), map.extractor.ToString(), result.loaded.id,
                 result.seconds);
    startup_.map_read_s = result.read_seconds;
    startup_.index_s = result.seconds - result.read_seconds;
    startup_.map_ready = Clock::now();
    std::vector<LocateStage*> locates;
    for (std::size_t i = 0; i < cameras_.size(); ++i) {
      locates.push_back(
          cameras_[i]->MakePipeline(map, std::move(result.localizers[i]), result.cameras[i]));
    }
    if (config_.rig) MakeRig(map, locates);
    swapper_ = std::make_unique<MapSwapper>(
        result, CreateFeatureExtractor(LocalizerOptionsFor(config_, map).extractor)->Info(),
        std::move(locates));
    phase_ = Phase::kWaitingForReaders;
    readers_deadline_ =
        Clock::now() + std::chrono::duration_cast<Clock::duration>(
                           std::chrono::duration<double>(config_.dds.wait_for_readers_s));
    PublishMapPoints(map);
    MaybeStartTracking();
    return true;
  }

  // Rig mode: every camera's locate stage hands its correspondences to the rig.
  void MakeRig(const KeypointMap& map, const std::vector<LocateStage*>& locates) {
    std::vector<RigCamera> parts;
    rig_outputs_.push_back(std::make_unique<PublisherOutput>(rig_publisher_.get()));
    for (std::size_t i = 0; i < cameras_.size(); ++i) {
      rig_outputs_.push_back(std::make_unique<PublisherOutput>(&cameras_[i]->publisher()));
      parts.push_back(
          {rig_outputs_.back().get(), locates[i], config_.cameras[i].base_from_camera.Inverse()});
    }
    const bool lossless =
        std::all_of(config_.cameras.begin(), config_.cameras.end(), [&](const CameraConfig& c) {
          return PipelineFor(config_, c).policy == DropPolicy::kLossless;
        });
    rig_ = std::make_unique<RigTracker>(
        FrameSetsFor(config_), PoseOptionsForMap(LocalizerOptionsFor(config_, map), map),
        std::move(parts), rig_outputs_.front().get(),
        static_cast<std::size_t>(config_.pipeline.max_keypoints), lossless);
    rig_status_.emplace(config_, config_.rig->name);
    for (std::size_t i = 0; i < cameras_.size(); ++i) {
      locates[i]->SetCorrespondenceSink(rig_->sink(i));
      cameras_[i]->FollowRig(&rig_->camera_last(i));
    }
  }

  // The map in use, for RViz and the view under the moving camera (latched): on each camera's
  // topic, or the rig's.
  void PublishMapPoints(const KeypointMap& map) {
    SetMapBounds(map);
    for (auto& camera : cameras_) camera->PublishMapPoints(map);
    if (rig_publisher_ && config_.dds.publish_map_points &&
        rig_publisher_->PublishMapPoints(map.positions)) {
      spdlog::info("published the map's {} keypoints on {}", map.size(),
                   dds::MapPointsTopic(config_.rig->name));
    }
  }

  // Initial poses must lie near the map in use (dds.inputs.map_margin_m around its points' box).
  void SetMapBounds(const KeypointMap& map) {
    if (map.positions.empty()) return;
    Eigen::Vector3d min = map.positions.front(), max = min;
    for (const Eigen::Vector3d& p : map.positions) {
      min = min.cwiseMin(p);
      max = max.cwiseMax(p);
    }
    for (auto& camera : cameras_) camera->publisher().SetMapBounds(min, max);
    if (rig_publisher_) rig_publisher_->SetMapBounds(min, max);
  }

  // Tracking starts once every camera has enough pose readers matched (deterministic replays),
  // or at once; all cameras together.
  void MaybeStartTracking() {
    const int wanted = config_.dds.wait_for_readers;
    int matched = std::numeric_limits<int>::max();
    if (rig_publisher_) {
      matched = rig_publisher_->matched_pose_readers();  // a rig is read as one body
    } else {
      for (auto& camera : cameras_) {
        matched = std::min(matched, camera->publisher().matched_pose_readers());
      }
    }
    if (wanted > 0 && matched < wanted) {
      if (Clock::now() <= readers_deadline_) return;
      spdlog::warn("{} of {} pose readers matched after {} s: starting anyway", matched, wanted,
                   config_.dds.wait_for_readers_s);
    } else if (wanted > 0) {
      spdlog::info("{} pose reader(s) matched", matched);
    }
    if (rig_) rig_->Start();
    for (auto& camera : cameras_) camera->Start();
    startup_.tracking = Clock::now();
    phase_ = Phase::kRunning;
  }

  // The way out, from any phase: the pipelines drained, a final status, the DDS participant
  // deleted. A map still loading cannot be interrupted (a large KD-tree is built in one call);
  // it holds nothing but memory, so the process ends without waiting for it.
  int Stop(int code) {
    service_.Stopping();
    std::vector<std::pair<std::string, const Pipeline*>> pipelines;
    for (const auto& camera : cameras_) pipelines.emplace_back(camera->name(), camera->pipeline());
    StopGuard guard(std::move(pipelines), config_.stop_timeout_ms);
    guard.Step("stopping the pipeline");
    for (auto& camera : cameras_) camera->StopPipeline();
    if (rig_) {
      guard.Step("solving the rig's last frame sets");
      rig_->Stop();
      for (auto& camera : cameras_) camera->ReadLast();
    }
    guard.Step("publishing the final status");
    PublishStatus("stopping");
    // Reliable readers get the final status before we vanish.
    for (auto& camera : cameras_) camera->publisher().FlushStatus(0.3);
    if (rig_publisher_) rig_publisher_->FlushStatus(0.3);
    const double seconds = SecondsBetween(start_, Clock::now());
    for (const auto& camera : cameras_) camera->LogSummary(seconds);
    if (rig_) LogRigSummary();
    guard.Step("deleting the pipeline", true);
    swapper_.reset();
    rig_.reset();  // it feeds the locate stages
    rig_outputs_.clear();
    for (auto& camera : cameras_) camera->DeletePipeline();
    guard.Step("deleting the DDS participant");
    // The participant goes with the last camera: no DDS state left behind.
    for (auto& camera : cameras_) camera->DeletePublisher();
    rig_publisher_.reset();
    if (loader_->loading()) {
      spdlog::info("exiting with a map load unfinished");
      spdlog::default_logger()->flush();
      std::_Exit(code);
    }
    guard.Step("stopping the map loader");
    loader_.reset();  // before the cameras its builder reads
    cameras_.clear();
    return code;
  }

  void SetMessage(const std::string& message) {
    for (auto& camera : cameras_) camera->SetMessage(message);
  }

  // What every camera's report shares: the map and the uptime.
  StatusInputs SharedInputs() const {
    StatusInputs in;
    if (swapper_) {
      in.map_id = swapper_->map_id();
      in.pending_map_id = swapper_->pending_id();
    }
    in.map_loading = loader_ && loader_->busy();
    in.uptime_s = SecondsBetween(start_, Clock::now());
    return in;
  }

  void Report(const std::vector<std::optional<Stage>>& stalled) {
    const StatusInputs shared = SharedInputs();
    std::string line;
    if (rig_status_) {
      const StatusInputs in = RigInputs(shared);
      const std::string state = rig_status_->State(in);
      rig_publisher_->PublishStatus(rig_status_->Status(state, in, Clock::now()));
      if (config_.dds.publish_diagnostics) {
        rig_publisher_->PublishDiagnostics(rig_status_->Diagnostics(state, in));
      }
      line = fmt::format("{} {} {:.1f} fps, {} poses; ", config_.rig->name, state,
                         rig_status_->fps(), in.last.published);
    }
    for (std::size_t i = 0; i < cameras_.size(); ++i) {
      line += (i == 0 ? "" : "; ") + cameras_[i]->Report(shared, stalled[i]);
    }
    service_.Status(line);
  }

  void PublishStatus(const std::string& state) {
    const StatusInputs shared = SharedInputs();
    for (auto& camera : cameras_) camera->PublishStatus(state, shared);
    if (rig_publisher_) {
      StatusReporter own(config_, config_.rig->name);
      rig_publisher_->PublishStatus(own.Status(state, RigInputs(shared), Clock::now()));
    }
  }

  // The rig's report: its frame sets, and which cameras they miss.
  StatusInputs RigInputs(const StatusInputs& shared) {
    StatusInputs in = shared;
    if (rig_) rig_->body_last().TakeNewest(&rig_last_);
    in.last = rig_last_;
    in.source = fmt::format("rig of {} cameras", cameras_.size());
    in.inputs = rig_publisher_->input_counters();
    if (rig_) {
      const FrameSetCounters c = rig_->counters();
      std::string missing;
      for (std::size_t i = 0; i < cameras_.size(); ++i) {
        missing += fmt::format("{}{} {} missing, {} late", i == 0 ? "" : "; ", cameras_[i]->name(),
                               c.missing[i], c.late[i]);
      }
      in.message = fmt::format("{} frame sets, {} complete ({})", c.sets, c.complete, missing);
    }
    return in;
  }

  void LogRigSummary() {
    const FrameSetCounters c = rig_->counters();
    const LastFrame& last = rig_last_;
    spdlog::info("rig {}: {} frame sets ({} complete), {} poses ({} ok, {} weak, {} lost)",
                 config_.rig->name, c.sets, c.complete, last.published, last.ok, last.weak,
                 last.published - last.ok - last.weak);
    for (std::size_t i = 0; i < cameras_.size(); ++i) {
      spdlog::info(
          "rig {}: camera {} missing from {} sets, {} frames late, {} given up, {} "
          "with no free slot",
          config_.rig->name, cameras_[i]->name(), c.missing[i], c.late[i], c.evicted[i],
          rig_->dropped(i));
    }
  }

  // rt/initialpose in a rig: the body's pose; each camera is matched near its own from it.
  void TakeRigInitialPose() {
    if (!rig_publisher_) return;
    dds::InitialPose pose;
    if (rig_publisher_->TakeInitialPose(&pose)) pending_rig_prior_ = pose.world_from_cam.Inverse();
    if (!pending_rig_prior_ || !rig_) return;
    for (std::size_t i = 0; i < cameras_.size(); ++i) {
      cameras_[i]->locate().OfferPrior(config_.cameras[i].base_from_camera.Inverse() *
                                       *pending_rig_prior_);
    }
    pending_rig_prior_.reset();
    SetMessage("initial pose received: the next frames are matched near it");
    spdlog::info("rig {}: initial pose received", config_.rig->name);
  }

  // Where the time from start to the first pose went: a restart after a watchdog kill costs
  // this much tracking.
  void LogStartup() const {
    std::int64_t first_ns = std::numeric_limits<std::int64_t>::max();
    for (const auto& camera : cameras_) {
      if (camera->last().published > 0)
        first_ns = std::min(first_ns, camera->last().first_publish_ns);
    }
    // The sink stamps the first pose with the same steady clock.
    const Clock::time_point now{std::chrono::nanoseconds(first_ns)};
    spdlog::info(
        "first frame published: ready {:.3f} s after start (DDS participant {:.3f} s, source "
        "{:.3f} s, map read {:.3f} s and indexed {:.3f} s on the loader's thread, waiting for "
        "readers {:.3f} s, first pose {:.3f} s after tracking started)",
        SecondsBetween(start_, now), SecondsBetween(start_, startup_.dds),
        SecondsBetween(startup_.dds, startup_.source), startup_.map_read_s, startup_.index_s,
        SecondsBetween(startup_.map_ready, startup_.tracking),
        SecondsBetween(startup_.tracking, now));
  }

  enum class Phase { kLoading, kWaitingForReaders, kRunning };

  const DaemonConfig& config_;
  ServiceState service_;
  Phase phase_ = Phase::kLoading;
  sigset_t signals_{};
  Clock::time_point start_;
  struct {
    Clock::time_point dds, source, map_ready, tracking;
    double map_read_s = 0, index_s = 0;
  } startup_;
  std::vector<std::unique_ptr<CameraTracker>> cameras_;
  std::unique_ptr<dds::Publisher> rig_publisher_;              // with a rig
  std::vector<std::unique_ptr<PublisherOutput>> rig_outputs_;  // the body's, then each camera's
  std::unique_ptr<RigTracker> rig_;
  std::optional<StatusReporter> rig_status_;
  LastFrame rig_last_;
  std::optional<Rigid3> pending_rig_prior_;  // body_from_world
  std::unique_ptr<MapLoader> loader_;
  std::unique_ptr<MapSwapper> swapper_;  // once the first map made the pipelines
  Clock::time_point readers_deadline_;
};

}  // namespace

int Run(const DaemonConfig& config) { return Run(config, MakeSystemdNotifier().get()); }

int Run(const DaemonConfig& config, Notifier* notifier) {
  try {
    return Daemon(config, notifier).Run();
  } catch (const InputError& e) {
    spdlog::error("{}", e.what());
  } catch (const IoError& e) {
    spdlog::error("{}", e.what());
  }
  return 1;
}

}  // namespace sextant::daemon
