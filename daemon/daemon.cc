#include "daemon.h"

#include "dds_sink.h"
#include "map_loader.h"
#include "source.h"

#include <fmt/format.h>
#include <signal.h>
#include <spdlog/spdlog.h>
#include <systemd/sd-daemon.h>

#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <functional>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>

#include "sextant/core/clock.h"
#include "sextant/core/error.h"
#include "sextant/core/statistics.h"
#include "sextant/dds/publisher.h"
#include "sextant/dds/topics.h"
#include "sextant/localize/frame_camera.h"

namespace sextant::daemon {
namespace {

using Clock = std::chrono::steady_clock;

void Notify(const std::string& message) { sd_notify(0, message.c_str()); }

// Fault injection for the tests: SEXTANT_TEST_STALL=STAGE:FRAME:MS blocks that stage for MS
// milliseconds when it reaches frame FRAME (a stuck stage, as the watchdog must see it).
std::function<void(Stage, const Frame&)> StallHookFromEnvironment() {
  const char* value = std::getenv("SEXTANT_TEST_STALL");
  if (value == nullptr || *value == 0) return {};
  std::string stage_name;
  std::uint64_t frame = 0;
  int ms = 0;
  std::istringstream in(value);
  std::getline(in, stage_name, ':');
  char colon = 0;
  if (!(in >> frame >> colon >> ms) || colon != ':' || ms < 0) {
    throw InputError(fmt::format("SEXTANT_TEST_STALL: expected STAGE:FRAME:MS, got '{}'", value));
  }
  std::optional<Stage> stage;
  for (int i = 0; i < kNumStages; ++i) {
    if (StageName(static_cast<Stage>(i)) == stage_name) stage = static_cast<Stage>(i);
  }
  if (!stage) throw InputError("SEXTANT_TEST_STALL: no stage named '" + stage_name + "'");
  spdlog::warn("test hook: the {} stage will stall for {} ms at frame {}", stage_name, ms, frame);
  return [stage = *stage, frame, ms](Stage s, const Frame& f) {
    if (s == stage && f.number == frame) {
      std::this_thread::sleep_for(std::chrono::milliseconds(ms));
    }
  };
}

class Daemon {
 public:
  explicit Daemon(const DaemonConfig& config) : config_(config) {}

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
    spdlog::info("DDS domain {}: publishing rt/{}/pose, rt/{}/pose_cov, {}/camera_pose, {}/status",
                 config_.dds.domain, config_.camera_name, config_.camera_name, config_.camera_name,
                 config_.camera_name);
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
    PublishStatus("starting", "");
    return Stop(Loop());
  }

 private:
  // Bounds the stop: if it still waits after stop_timeout_ms (a stage stuck in a driver or in
  // DDS), says on what and ends the process with exit code 1 instead of holding systemd until
  // TimeoutStopSec. A plain thread and a condition variable: this is the way out, not the hot
  // path.
  class StopGuard {
   public:
    StopGuard(const Pipeline* pipeline, int timeout_ms)
        : pipeline_(pipeline), timeout_ms_(timeout_ms), thread_([this] { Watch(); }) {}
    ~StopGuard() {
      {
        std::lock_guard lock(mutex_);
        done_ = true;
      }
      wake_.notify_all();
      thread_.join();
    }
    StopGuard(const StopGuard&) = delete;
    StopGuard& operator=(const StopGuard&) = delete;
    // `pipeline_gone`: the pipeline is about to be deleted, so it is no longer asked.
    void Step(const char* step, bool pipeline_gone = false) {
      std::lock_guard lock(mutex_);
      step_ = step;
      if (pipeline_gone) pipeline_ = nullptr;
    }

   private:
    void Watch() {
      std::unique_lock lock(mutex_);
      const auto timeout = std::chrono::milliseconds(timeout_ms_);
      if (wake_.wait_for(lock, timeout, [this] { return done_; })) return;
      std::string detail;
      if (pipeline_ != nullptr) {
        if (const std::optional<Stage> stalled = pipeline_->Stalled(MonotonicNs())) {
          detail = fmt::format("stalled: {}; ", StageName(*stalled));
        }
        std::string running;
        for (Stage stage : pipeline_->Unfinished()) {
          running += fmt::format("{}{}", running.empty() ? "" : ", ", StageName(stage));
        }
        detail = " (" + detail + "threads still running: " + running + ")";
      }
      spdlog::error("stop timed out after {} ms while {}{}; exiting with code 1", timeout_ms_,
                    step_, detail);
      spdlog::default_logger()->flush();
      std::_Exit(1);
    }

    const Pipeline* pipeline_;
    const int timeout_ms_;
    std::mutex mutex_;
    std::condition_variable wake_;
    const char* step_ = "stopping";
    bool done_ = false;
    std::thread thread_;  // last: starts once the members above exist
  };

  // Until a stop signal, the end of a replay (exit_at_end) or a first map that cannot be
  // loaded; returns the exit code. Every pass takes at most ~50 ms in every phase, so that the
  // status keeps its period, the watchdog its pings and the signals their answer.
  int Loop() {
    std::uint64_t watchdog_usec = 0;
    const bool watchdog = sd_watchdog_enabled(0, &watchdog_usec) > 0;
    const auto status_period = std::chrono::milliseconds(config_.status_period_ms);
    auto next_status = Clock::now() + status_period;
    auto next_ping = Clock::now();
    while (true) {
      timespec wait{0, 50'000'000};
      siginfo_t info;
      const int signal = sigtimedwait(&signals_, &info, &wait);
      if (signal == SIGTERM || signal == SIGINT) {
        spdlog::info("{}: stopping", signal == SIGTERM ? "SIGTERM" : "SIGINT");
        return 0;
      }
      if (signal == SIGHUP) RequestReload();
      if (std::optional<MapLoader::Result> result = loader_->Take()) {
        if (!Apply(std::move(*result))) return 1;
      }
      if (phase_ == Phase::kWaitingForReaders) MaybeStartTracking();
      if (pipeline_) FollowSwaps();
      TakeInitialPose();
      ReadLast();
      if (!ready_ && last_.published > 0) {
        ready_ = true;
        Notify("READY=1\nSTATUS=tracking");
        LogStartup();
      }
      const auto now = Clock::now();
      const std::optional<Stage> stalled =
          pipeline_ ? pipeline_->Stalled(MonotonicNs()) : std::nullopt;
      if (watchdog && !stalled && now >= next_ping) {
        Notify("WATCHDOG=1");
        next_ping = now + std::chrono::microseconds(watchdog_usec / 2);
      }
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

  // A finished load: the first map starts the pipeline; a later one is offered to the locate
  // stage, or refused with the old map kept. False when the first map cannot be used.
  bool Apply(MapLoader::Result result) {
    if (phase_ == Phase::kLoading) {
      if (!result.localizer) {
        spdlog::error("{}", result.error);
        return false;
      }
      const KeypointMap& map = *result.loaded.map;
      map_id_ = result.loaded.id;
      spdlog::info("map {}: {} keypoints, extractor {} (id {}), loaded in {:.2f} s",
                   config_.map.string(), map.size(), map.extractor.ToString(), map_id_,
                   result.seconds);
      startup_.map_read_s = result.read_seconds;
      startup_.index_s = result.seconds - result.read_seconds;
      startup_.map_ready = Clock::now();
      camera_ = result.camera;
      extractor_ = map.extractor;
      localizer_options_ = LocalizerOptionsFor(map);
      sink_ = std::make_unique<DdsSink>(publisher_.get());
      PipelineOptions pipeline_options = config_.pipeline;
      pipeline_options.before_stage = StallHookFromEnvironment();
      pipeline_ = std::make_unique<Pipeline>(
          pipeline_options, source_.get(),
          MakeExtractStages(localizer_options_.extractor, pipeline_options.extract_workers,
                            pipeline_options.extract_threads),
          std::make_unique<LocateStage>(std::move(result.localizer), camera_, config_.tracking),
          sink_.get());
      phase_ = Phase::kWaitingForReaders;
      readers_deadline_ =
          Clock::now() + std::chrono::duration_cast<Clock::duration>(
                             std::chrono::duration<double>(config_.dds.wait_for_readers_s));
      PublishMapPoints(map);
      MaybeStartTracking();
      FinishReload();
      return true;
    }
    std::string refusal = result.error;
    if (refusal.empty() && !(result.loaded.map->extractor == extractor_)) {
      // The extract stage keeps its extractor: descriptors of another one do not compare.
      refusal = fmt::format("the map was built with {} but sextantd extracts {}; restart it",
                            result.loaded.map->extractor.ToString(), extractor_.ToString());
    }
    if (refusal.empty() && !SameCamera(result.camera, camera_)) {
      refusal = "the map's training camera differs from the one in use; restart sextantd";
    }
    if (!refusal.empty()) {
      message_ = "map reload refused, the old map is kept: " + refusal;
      spdlog::error("{}", message_);
    } else {
      auto swap = std::make_unique<LocateStage::LocalizerSwap>();
      swap->localizer = std::move(result.localizer);
      swap->generation = result.generation;
      // A pending map that no frame took yet is replaced, and freed here, on the main thread.
      if (std::unique_ptr<LocateStage::LocalizerSwap> replaced =
              pipeline_->locate().OfferLocalizer(std::move(swap))) {
        spdlog::info("map {} replaced by a newer load before any frame used it", pending_id_);
      }
      pending_id_ = result.loaded.id;
      pending_map_ = result.loaded.map;
      pending_generation_ = result.generation;
      pending_keypoints_ = result.loaded.map->size();
      message_ = fmt::format("map loaded ({} keypoints, {:.2f} s), waiting for a frame",
                             pending_keypoints_, result.seconds);
      spdlog::info("map {} loaded in {:.2f} s: {} keypoints; swapped in before the next frame",
                   pending_id_, result.seconds, pending_keypoints_);
    }
    FinishReload();
    return true;
  }

  static bool SameCamera(const Camera& a, const Camera& b) {
    return a.width == b.width && a.height == b.height && a.fx == b.fx && a.fy == b.fy &&
           a.cx == b.cx && a.cy == b.cy && a.k1 == b.k1 && a.k2 == b.k2 && a.p1 == b.p1 &&
           a.p2 == b.p2;
  }

  void RequestReload() {
    spdlog::info("SIGHUP: reloading the map {}", config_.map.string());
    if (!reloading_) Notify("RELOADING=1");
    reloading_ = true;
    loader_->Request();
  }

  // systemd hears READY=1 again once no load is left (the last one applied or refused).
  void FinishReload() {
    if (reloading_ && !loader_->busy()) {
      reloading_ = false;
      Notify("READY=1");
    }
  }

  // Frees the localizer a swap replaced (here, not on the locate thread), and follows the
  // pending map into use.
  void FollowSwaps() {
    pipeline_->locate().TakeRetired();
    if (pending_generation_ != 0 &&
        pipeline_->locate().active_generation() == pending_generation_) {
      map_id_ = pending_id_;
      pending_id_.clear();
      pending_generation_ = 0;
      message_ = fmt::format("map reloaded ({} keypoints)", pending_keypoints_);
      spdlog::info("{}, id {}", message_, map_id_);
      PublishMapPoints(*pending_map_);
      pending_map_.reset();
    }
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
    Notify("STOPPING=1");
    StopGuard guard(pipeline_.get(), config_.stop_timeout_ms);
    if (pipeline_) {
      guard.Step("stopping the pipeline");
      pipeline_->Stop();
      ReadLast();
    }
    guard.Step("publishing the final status");
    PublishStatus("stopping", "");
    publisher_->FlushStatus(0.3);  // reliable readers get the final status before we vanish
    if (pipeline_) LogSummary();
    guard.Step("deleting the pipeline", true);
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

  void Report(std::optional<Stage> stalled) {
    std::string state;
    std::string stage;
    if (stalled) {
      state = "stalled";
      stage = std::string(StageName(*stalled));
      // Once per stage and stall: a slow frame in one stage may run into a stall of the next.
      if (stall_logged_stage_ != stage) {
        spdlog::error("the {} stage has been stuck on one frame for more than {} ms", stage,
                      config_.pipeline.stall_timeout_ms);
        stall_logged_stage_ = stage;
      }
    } else {
      stall_logged_stage_.clear();
      if (source_->state() == SourceState::kReopening) {
        state = "camera_lost";
      } else if (last_.published == 0) {
        state = "starting";
      } else {
        state = dds::TrackingStateName(last_.state);  // the last pose's verdict
      }
    }
    if (state != last_state_) {
      const std::string detail = source_->last_error();
      if (state == "camera_lost" || state == "stalled") {
        spdlog::warn("state: {}{}", state, detail.empty() ? "" : " (" + detail + ")");
      } else {
        spdlog::info("state: {}", state);
      }
      last_state_ = state;
    }
    PublishStatus(state, stage);
    PublishDiagnostics(state, stage);
    Notify(fmt::format("STATUS={} {:.1f} fps, {} poses", state, fps_, last_.published));
  }

  // Where the time from start to the first pose went: a restart after a watchdog kill costs
  // this much tracking.
  void LogStartup() const {
    auto seconds = [](Clock::time_point from, Clock::time_point to) {
      return std::chrono::duration<double>(to - from).count();
    };
    // The sink stamps the first pose with the same steady clock.
    const Clock::time_point now{std::chrono::nanoseconds(last_.first_publish_ns)};
    spdlog::info(
        "first frame published: ready {:.3f} s after start (DDS participant {:.3f} s, source "
        "{:.3f} s, map read {:.3f} s and indexed {:.3f} s on the loader's thread, waiting for "
        "readers {:.3f} s, first pose {:.3f} s after tracking started)",
        seconds(start_, now), seconds(start_, startup_.dds), seconds(startup_.dds, startup_.source),
        startup_.map_read_s, startup_.index_s, seconds(startup_.map_ready, startup_.tracking),
        seconds(startup_.tracking, now));
  }

  void PublishStatus(const std::string& state, const std::string& stalled_stage) {
    const auto now = Clock::now();
    const double seconds = std::chrono::duration<double>(now - last_report_).count();
    if (last_report_.time_since_epoch().count() != 0 && seconds > 0) {
      fps_ = static_cast<double>(last_.published - last_report_published_) / seconds;
    }
    last_report_ = now;
    last_report_published_ = last_.published;
    dds::StatusSample status;
    status.state = state;
    status.stalled_stage = stalled_stage;
    status.map_path = config_.map.string();
    status.map_id = map_id_;
    status.pending_map_id = pending_id_;
    status.map_loading = loader_ && loader_->busy();
    status.source = source_ ? source_->Describe() : "";
    status.message = message_;
    status.fps = fps_;
    status.uptime_s = std::chrono::duration<double>(now - start_).count();
    if (pipeline_) {
      const PipelineCounters counters = pipeline_->Counters();
      status.frames_captured = counters.stages[0].processed;
      status.skipped_frames = counters.read_skipped;
      for (int i = 0; i < kNumStages; ++i) status.drops[i] = counters.stages[i].dropped;
    }
    status.poses_published = last_.published;
    publisher_->PublishStatus(status);
  }

  // diagnostic_msgs for ROS tools (rqt_robot_monitor, the diagnostic aggregator): the level from
  // the state, the figures as key/values.
  void PublishDiagnostics(const std::string& state, const std::string& stalled_stage) {
    if (!config_.dds.publish_diagnostics) return;
    dds::DiagnosticsSample d;
    d.stamp_ns = ClockNs(CLOCK_REALTIME);
    d.name = "sextant: " + config_.camera_name;
    d.hardware_id = source_ ? source_->Describe() : "";
    // The states are the status's: the last verdict (ok, weak, lost) or the daemon's own.
    if (state == "ok") {
      d.level = dds::DiagnosticLevel::kOk;
      d.message = "tracking";
    } else if (state == "weak" || state == "starting" || state == "stopping") {
      d.level = dds::DiagnosticLevel::kWarn;
      d.message = state == "weak" ? "tracking with few inliers" : state;
    } else {
      d.level = dds::DiagnosticLevel::kError;
      d.message = state == "stalled"       ? "the " + stalled_stage + " stage is stuck"
                  : state == "camera_lost" ? "camera lost: " + source_->last_error()
                                           : "lost: no pose";
    }
    const auto recent_count =
        static_cast<std::ptrdiff_t>(std::min<std::uint64_t>(last_.published, LastFrame::kRecent));
    const std::vector<double> recent(last_.recent_total_ms.begin(),
                                     last_.recent_total_ms.begin() + recent_count);
    const double p50 = recent.empty() ? 0 : Percentile(recent, 50);
    const double p99 = recent.empty() ? 0 : Percentile(recent, 99);
    std::uint64_t drops = 0;
    if (pipeline_) {
      for (const auto& stage : pipeline_->Counters().stages) drops += stage.dropped;
    }
    d.values = {
        {"state", state},
        {"inliers", std::to_string(last_.inliers)},
        {"fps", fmt::format("{:.1f}", fps_)},
        {"latency_p50_ms", fmt::format("{:.1f}", p50)},
        {"latency_p99_ms", fmt::format("{:.1f}", p99)},
        {"drops", std::to_string(drops)},
        {"poses_published", std::to_string(last_.published)},
        {"map_id", map_id_},
        {"map", config_.map.string()},
        {"camera_device", d.hardware_id},
    };
    if (!config_.dds.tf.odom_frame.empty()) {
      d.values.emplace_back("odometry_received", std::to_string(publisher_->odometry_received()));
      d.values.emplace_back("tf_skipped", std::to_string(publisher_->tf_skipped()));
    }
    publisher_->PublishDiagnostics(d);
  }

  void LogSummary() {
    const PipelineCounters c = pipeline_->Counters();
    spdlog::info(
        "stopped after {:.1f} s: {} frames captured, {} poses published ({} tracked: {} ok, {} "
        "weak; {} lost), drops capture {} extract {} locate {} publish {}, {} frames skipped "
        "by the source",
        std::chrono::duration<double>(Clock::now() - start_).count(), c.stages[0].processed,
        last_.published, last_.ok + last_.weak, last_.ok, last_.weak,
        last_.published - last_.ok - last_.weak, c.stages[0].dropped, c.stages[1].dropped,
        c.stages[2].dropped, c.stages[3].dropped, c.read_skipped);
    if (sink_->failures() > 0) spdlog::warn("{} pose samples refused by DDS", sink_->failures());
  }

  enum class Phase { kLoading, kWaitingForReaders, kRunning };

  const DaemonConfig& config_;
  Phase phase_ = Phase::kLoading;
  LocalizerOptions localizer_options_;
  ExtractorInfo extractor_;  // the extract stage's; a reloaded map must have been built with it
  std::unique_ptr<MapLoader> loader_;
  bool reloading_ = false;  // RELOADING=1 told to systemd, READY=1 not yet
  std::string pending_id_;  // a loaded map offered to the locate stage, not yet in use
  std::shared_ptr<const KeypointMap> pending_map_;  // its keypoints, published once in use
  std::optional<Rigid3> pending_prior_;             // an initial pose before the pipeline
  std::uint64_t pending_generation_ = 0;
  std::size_t pending_keypoints_ = 0;
  Clock::time_point readers_deadline_;
  sigset_t signals_{};
  Clock::time_point start_;
  struct {
    Clock::time_point dds, source, map_ready, tracking;
    double map_read_s = 0, index_s = 0;
  } startup_;
  std::string map_id_;
  std::unique_ptr<FrameSource> source_;
  Camera camera_;
  std::unique_ptr<dds::Publisher> publisher_;
  std::unique_ptr<DdsSink> sink_;
  std::unique_ptr<Pipeline> pipeline_;
  LastFrame last_;
  bool ready_ = false;
  std::string stall_logged_stage_;  // the stage whose stall was logged; empty: none
  std::string last_state_;
  std::string message_;
  double fps_ = 0;
  Clock::time_point last_report_{};
  std::uint64_t last_report_published_ = 0;
};

}  // namespace

int Run(const DaemonConfig& config) {
  try {
    return Daemon(config).Run();
  } catch (const InputError& e) {
    spdlog::error("{}", e.what());
  } catch (const IoError& e) {
    spdlog::error("{}", e.what());
  }
  return 1;
}

}  // namespace sextant::daemon
