#include "daemon.h"

#include <fmt/format.h>
#include <signal.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdlib>
#include <memory>
#include <optional>

#include "dds_sink.h"
#include "map_loader.h"
#include "map_swapper.h"
#include "notifier.h"
#include "sextant/core/clock.h"
#include "sextant/core/error.h"
#include "sextant/dds/publisher.h"
#include "sextant/dds/topics.h"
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

class Daemon {
 public:
  Daemon(const DaemonConfig& config, Notifier* notifier)
      : config_(config), service_(notifier), status_(config) {}

  int Run() {
    start_ = Clock::now();
    // Every thread started from here on inherits the blocked set: the signals wait for the main
    // loop's sigtimedwait, never interrupt a stage or the map loader.
    sigemptyset(&signals_);
    for (int s : {SIGTERM, SIGINT, SIGHUP}) sigaddset(&signals_, s);
    pthread_sigmask(SIG_BLOCK, &signals_, nullptr);

    dds::PublisherOptions dds_options = config_.dds;
    dds_options.camera = config_.camera_name;
    publisher_ = dds::Publisher::Create(dds_options);
    startup_.dds = Clock::now();
    const std::string& name = config_.camera_name;
    spdlog::info("DDS domain {}: publishing rt/{}/pose, rt/{}/pose_cov, {}/camera_pose, {}/status",
                 config_.dds.domain, name, name, name, name);
    source_ = OpenSource(config_);
    startup_.source = Clock::now();
    spdlog::info("source: {}", source_->Describe());
    // The loader's thread builds each map's localizer, sized for this source's frames.
    const int width = source_->width(), height = source_->height();
    loader_ = std::make_unique<MapLoader>(
        config_.map,
        [this, width, height](const std::shared_ptr<const KeypointMap>& map, Camera* camera) {
          *camera =
              FrameCamera(*map, config_.intrinsics ? &*config_.intrinsics : nullptr, width, height);
          auto localizer = std::make_unique<Localizer>(map, LocalizerOptionsFor(*map));
          localizer->Reserve(static_cast<std::size_t>(config_.pipeline.max_keypoints), *camera);
          return localizer;
        });
    spdlog::info("loading the map {}", config_.map.string());
    loader_->Request();
    PublishStatus("starting");
    return Stop(Loop());
  }

 private:
  // Until a stop signal, the end of a replay (exit_at_end) or a first map that cannot be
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
          if (!StartPipeline(std::move(*result))) return 1;
        } else {
          message_ = swapper_->Offer(std::move(*result));
        }
        if (!loader_->busy()) service_.OnLoaderIdle();
      }
      if (phase_ == Phase::kWaitingForReaders) MaybeStartTracking();
      if (swapper_) {
        if (std::shared_ptr<const KeypointMap> in_use = swapper_->Follow(&message_)) {
          PublishMapPoints(*in_use);
        }
      }
      TakeInitialPose();
      ReadLast();
      if (service_.OnPublished(last_.published)) LogStartup();
      const auto now = Clock::now();
      const std::optional<Stage> stalled =
          pipeline_ ? pipeline_->Stalled(MonotonicNs()) : std::nullopt;
      service_.Tick(now, stalled.has_value());
      if (now >= next_status) {
        Report(stalled);
        next_status = now + status_period;
      }
      if (config_.exit_at_end && phase_ == Phase::kRunning && pipeline_->Finished()) {
        spdlog::info("the replay ended");
        return 0;
      }
    }
  }

  // The first map: the pipeline is made for it. False when it cannot be used.
  bool StartPipeline(MapLoader::Result result) {
    if (!result.localizer) {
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
    sink_ = std::make_unique<DdsSink>(publisher_.get());
    PipelineOptions pipeline_options = config_.pipeline;
    pipeline_options.before_stage = StallHookFromEnvironment();
    const LocalizerOptions localizer_options = LocalizerOptionsFor(map);
    const Camera camera = result.camera;
    auto locate =
        std::make_unique<LocateStage>(std::move(result.localizer), camera, config_.tracking);
    swapper_ = std::make_unique<MapSwapper>(result, locate.get());
    pipeline_ = std::make_unique<Pipeline>(
        pipeline_options, source_.get(),
        MakeExtractStages(localizer_options.extractor, pipeline_options.extract_workers,
                          pipeline_options.extract_threads),
        std::move(locate), sink_.get());
    phase_ = Phase::kWaitingForReaders;
    readers_deadline_ =
        Clock::now() + std::chrono::duration_cast<Clock::duration>(
                           std::chrono::duration<double>(config_.dds.wait_for_readers_s));
    PublishMapPoints(map);
    MaybeStartTracking();
    return true;
  }

  // The map in use, for RViz and the view under the moving camera (latched).
  void PublishMapPoints(const KeypointMap& map) {
    if (!config_.dds.publish_map_points) return;
    if (publisher_->PublishMapPoints(map.positions)) {
      spdlog::info("published the map's {} keypoints on {}", map.size(),
                   dds::MapPointsTopic(config_.camera_name));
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
      spdlog::info("{}", message_);
    }
  }

  // Tracking starts once enough pose readers have matched (deterministic replays), or at once.
  void MaybeStartTracking() {
    const int wanted = config_.dds.wait_for_readers;
    const int matched = publisher_->matched_pose_readers();
    if (wanted > 0 && matched < wanted) {
      if (Clock::now() <= readers_deadline_) return;
      spdlog::warn("{} of {} pose readers matched after {} s: starting anyway", matched, wanted,
                   config_.dds.wait_for_readers_s);
    } else if (wanted > 0) {
      spdlog::info("{} pose reader(s) matched", matched);
    }
    pipeline_->Start();
    startup_.tracking = Clock::now();
    phase_ = Phase::kRunning;
    spdlog::info("tracking started ({} policy)",
                 config_.pipeline.policy == DropPolicy::kLossless ? "lossless" : "newest-wins");
  }

  // The way out, from any phase: the pipeline drained, a final status, the DDS participant
  // deleted. A map still loading cannot be interrupted (a large KD-tree is built in one call);
  // it holds nothing but memory, so the process ends without waiting for it.
  int Stop(int code) {
    service_.Stopping();
    StopGuard guard(pipeline_.get(), config_.stop_timeout_ms);
    if (pipeline_) {
      guard.Step("stopping the pipeline");
      pipeline_->Stop();
      ReadLast();
    }
    guard.Step("publishing the final status");
    PublishStatus("stopping");
    publisher_->FlushStatus(0.3);  // reliable readers get the final status before we vanish
    if (pipeline_) LogSummary();
    guard.Step("deleting the pipeline", true);
    swapper_.reset();
    pipeline_.reset();
    guard.Step("deleting the DDS participant");
    publisher_.reset();  // deletes the participant: no DDS state left behind
    if (loader_->loading()) {
      spdlog::info("exiting with a map load unfinished");
      spdlog::default_logger()->flush();
      std::_Exit(code);
    }
    guard.Step("stopping the map loader");
    loader_.reset();
    return code;
  }

  LocalizerOptions LocalizerOptionsFor(const KeypointMap& map) const {
    LocalizerOptions options = config_.localizer;
    if (config_.extractor_from_map) {
      options.extractor = ExtractorOptionsFromInfo(map.extractor);
      options.extractor.max_features = config_.localizer.extractor.max_features;
    }
    return options;
  }

  void ReadLast() {
    if (sink_) sink_->last().TakeNewest(&last_);
  }

  StatusInputs Inputs(std::optional<Stage> stalled) const {
    StatusInputs in;
    in.stalled = stalled;
    if (source_) {
      in.source_state = source_->state();
      in.source = source_->Describe();
      in.source_error = source_->last_error();
    }
    in.last = last_;
    if (pipeline_) in.counters = pipeline_->Counters();
    if (swapper_) {
      in.map_id = swapper_->map_id();
      in.pending_map_id = swapper_->pending_id();
    }
    in.message = message_;
    in.map_loading = loader_ && loader_->busy();
    in.uptime_s = SecondsBetween(start_, Clock::now());
    if (!config_.dds.tf.odom_frame.empty()) {
      in.odometry_received = publisher_->odometry_received();
      in.tf_skipped = publisher_->tf_skipped();
    }
    return in;
  }

  void Report(std::optional<Stage> stalled) {
    const StatusInputs in = Inputs(stalled);
    const std::string state = status_.State(in);
    publisher_->PublishStatus(status_.Status(state, in, Clock::now()));
    if (config_.dds.publish_diagnostics)
      publisher_->PublishDiagnostics(status_.Diagnostics(state, in));
    service_.Status(fmt::format("{} {:.1f} fps, {} poses", state, status_.fps(), last_.published));
  }

  // A state of the daemon's own (starting, stopping) rather than of the tracking.
  void PublishStatus(const std::string& state) {
    publisher_->PublishStatus(status_.Status(state, Inputs(std::nullopt), Clock::now()));
  }

  // Where the time from start to the first pose went: a restart after a watchdog kill costs
  // this much tracking.
  void LogStartup() const {
    // The sink stamps the first pose with the same steady clock.
    const Clock::time_point now{std::chrono::nanoseconds(last_.first_publish_ns)};
    spdlog::info(
        "first frame published: ready {:.3f} s after start (DDS participant {:.3f} s, source "
        "{:.3f} s, map read {:.3f} s and indexed {:.3f} s on the loader's thread, waiting for "
        "readers {:.3f} s, first pose {:.3f} s after tracking started)",
        SecondsBetween(start_, now), SecondsBetween(start_, startup_.dds),
        SecondsBetween(startup_.dds, startup_.source), startup_.map_read_s, startup_.index_s,
        SecondsBetween(startup_.map_ready, startup_.tracking),
        SecondsBetween(startup_.tracking, now));
  }

  void LogSummary() {
    const PipelineCounters c = pipeline_->Counters();
    spdlog::info(
        "stopped after {:.1f} s: {} frames captured, {} poses published ({} tracked: {} ok, {} "
        "weak; {} lost), drops capture {} extract {} locate {} publish {}, {} frames skipped "
        "by the source",
        SecondsBetween(start_, Clock::now()), c.stages[0].processed, last_.published,
        last_.ok + last_.weak, last_.ok, last_.weak, last_.published - last_.ok - last_.weak,
        c.stages[0].dropped, c.stages[1].dropped, c.stages[2].dropped, c.stages[3].dropped,
        c.read_skipped);
    if (sink_->failures() > 0) spdlog::warn("{} pose samples refused by DDS", sink_->failures());
  }

  enum class Phase { kLoading, kWaitingForReaders, kRunning };

  const DaemonConfig& config_;
  ServiceState service_;
  StatusReporter status_;
  Phase phase_ = Phase::kLoading;
  sigset_t signals_{};
  Clock::time_point start_;
  struct {
    Clock::time_point dds, source, map_ready, tracking;
    double map_read_s = 0, index_s = 0;
  } startup_;
  std::unique_ptr<dds::Publisher> publisher_;
  std::unique_ptr<FrameSource> source_;
  std::unique_ptr<MapLoader> loader_;
  std::unique_ptr<DdsSink> sink_;
  std::unique_ptr<MapSwapper> swapper_;  // once the first map made the pipeline
  std::unique_ptr<Pipeline> pipeline_;
  std::optional<Rigid3> pending_prior_;  // an initial pose that came before the pipeline
  Clock::time_point readers_deadline_;
  LastFrame last_;
  std::string message_;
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
