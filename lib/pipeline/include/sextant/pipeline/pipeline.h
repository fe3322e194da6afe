// The threads of the tracker: capture -> extract -> locate -> publish, joined by SPSC rings of
// frame pointers, frames from a pool made at start. Each stage counts what it processed and
// what it dropped, and says when it has been busy with one frame for too long (a stall).
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string_view>
#include <thread>
#include <vector>

#include "sextant/capture/frame_source.h"
#include "sextant/pipeline/frame.h"
#include "sextant/pipeline/spsc_ring.h"
#include "sextant/pipeline/stages.h"

namespace sextant {

enum class Stage : std::uint8_t { kCapture = 0, kExtract = 1, kLocate = 2, kPublish = 3 };
inline constexpr int kNumStages = 4;
std::string_view StageName(Stage stage);

enum class DropPolicy : std::uint8_t {
  kNewestWins,  // real time: a full queue gives up its oldest frame, counted as dropped
  kLossless,    // deterministic replays: a full queue makes the stage before it wait
};

struct PipelineOptions {
  DropPolicy policy = DropPolicy::kNewestWins;
  // Frames waiting before each stage after capture. 1 keeps latency lowest under newest-wins: a
  // frame never waits behind another for the slowest stage.
  int queue_capacity = 1;
  int max_keypoints = 8192;     // the pool's reserved feature capacity per frame
  int stall_timeout_ms = 3000;  // a stage busy with one frame longer than this has stalled
  // Test hook, called by each stage's thread before it processes a frame (a test blocks it
  // to simulate a stall). Empty in production.
  std::function<void(Stage, const Frame&)> before_stage;
  void Check() const;
};

struct StageCounters {
  std::uint64_t processed = 0;  // frames this stage finished
  std::uint64_t dropped = 0;    // frames dropped before this stage (evicted from its queue)
  double busy_ms = 0;           // total time spent processing
};

struct PipelineCounters {
  std::array<StageCounters, kNumStages> stages;
  std::uint64_t read_skipped = 0;  // the source's skipped frames (corrupt, missing, size)
  std::uint64_t pool_exhausted =
      0;  // frames captured with no free buffer (counted as capture drops)
};

class Pipeline {
 public:
  // The pipeline borrows the source and sink (they outlive it) and owns the stages.
  Pipeline(const PipelineOptions& options, FrameSource* source,
           std::unique_ptr<ExtractStage> extract, std::unique_ptr<LocateStage> locate,
           PoseSink* sink);
  ~Pipeline();  // Stop()s
  Pipeline(const Pipeline&) = delete;
  Pipeline& operator=(const Pipeline&) = delete;

  void Start();
  // Stops capture, lets the frames in flight drain through publish, joins the threads.
  void Stop();
  // True once the source ended (replay without loop) and every frame has been published.
  bool Finished() const { return finished_.load(std::memory_order_acquire); }

  PipelineCounters Counters() const;
  // The first stage that has been busy with one frame for longer than the stall timeout, or
  // nothing; `now_ns` on the monotonic clock.
  std::optional<Stage> Stalled(std::int64_t now_ns) const;
  // The stages whose thread has not ended yet (after Stop() began: what a slow stop waits for).
  std::vector<Stage> Unfinished() const;
  LocateStage& locate() { return *locate_; }
  SourceState source_state() const { return source_->state(); }

 private:
  struct StageState {
    std::atomic<std::uint64_t> processed{0};
    std::atomic<std::uint64_t> dropped{0};
    std::atomic<std::int64_t> busy_ns{0};
    std::atomic<std::int64_t> busy_since_ns{0};  // 0 when idle or waiting for input
  };
  using Ring = SpscRing<Frame*>;

  void CaptureLoop();
  void ExtractLoop();
  void LocateLoop();
  void PublishLoop();
  // Hands a frame to the next stage's queue under the drop policy; false if stopping.
  void Forward(Frame* frame, Ring& ring, Stage next);
  // Waits for a frame from `ring`; nullptr once `upstream_done` and the ring is empty.
  Frame* Next(Ring& ring, const std::atomic<bool>& upstream_done);
  void Begin(Stage stage, const Frame& frame);
  void End(Stage stage);

  PipelineOptions options_;
  FrameSource* source_;
  std::unique_ptr<ExtractStage> extract_;
  std::unique_ptr<LocateStage> locate_;
  PoseSink* sink_;
  std::unique_ptr<FramePool> pool_;
  Ring to_extract_, to_locate_, to_publish_;
  std::array<StageState, kNumStages> stages_;
  std::atomic<std::uint64_t> pool_exhausted_{0};
  std::atomic<bool> stop_{false};
  std::atomic<bool> capture_done_{false}, extract_done_{false}, locate_done_{false};
  std::atomic<bool> finished_{false};
  std::array<std::thread, kNumStages> threads_;
  bool started_ = false;
};

}  // namespace sextant
