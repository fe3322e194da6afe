// The threads of the tracker: capture -> extract (one or more workers) -> locate -> publish,
// joined by SPSC rings of frame pointers, frames from a pool made at start. Extraction is the
// slow stage, so several workers take frames in turn and locate puts them back in order. Each stage
// counts what it processed and what it dropped, and says when it has been busy with one frame for
// too long (a stall).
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
#include "sextant/core/event_count.h"
#include "sextant/pipeline/frame.h"
#include "sextant/pipeline/spsc_ring.h"
#include "sextant/pipeline/stages.h"

namespace sextant {

enum class Stage : std::uint8_t { kCapture = 0, kExtract = 1, kLocate = 2, kPublish = 3 };
inline constexpr int kNumStages = 4;
inline constexpr int kMaxExtractWorkers = 8;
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
  // Threads extracting features, each with its own extractor, on frames in turn (frame n on
  // worker n % workers when lossless, an idle one under newest-wins). Throughput grows with
  // them up to the cores; one frame's latency does not.
  int extract_workers = 2;
  // Threads on each frame inside a worker (sextant-sift only: the blurs and descriptors split;
  // the features are the same). Cuts one frame's latency, at some cost in throughput.
  int extract_threads = 1;
  int max_keypoints = 8192;     // the pool's reserved feature capacity per frame
  int stall_timeout_ms = 3000;  // a stage busy with one frame longer than this has stalled
  // Test hook, called by each stage's thread before it processes a frame (a test blocks it
  // to simulate a stall); extract workers call it concurrently. Empty in production.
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
  // The pipeline borrows the source and sink (they outlive it) and owns the stages: one
  // extract stage per worker (`options.extract_workers` of them).
  Pipeline(const PipelineOptions& options, FrameSource* source,
           std::vector<std::unique_ptr<ExtractStage>> extract, std::unique_ptr<LocateStage> locate,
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
  const ExtractStage& extract() const { return *extract_.front(); }
  SourceState source_state() const { return source_->state(); }

 private:
  struct StageState {
    std::atomic<std::uint64_t> processed{0};
    std::atomic<std::uint64_t> dropped{0};
    std::atomic<std::int64_t> busy_ns{0};
    std::atomic<std::int64_t> busy_since_ns{0};  // 0 when idle or waiting for input
  };
  using Ring = SpscRing<Frame*>;

  struct ExtractWorker {
    explicit ExtractWorker(std::size_t capacity) : in(capacity), out(capacity) {}
    ExtractStage* stage = nullptr;  // owned by extract_
    Ring in, out;
    std::atomic<std::int64_t> busy_since_ns{0};
    std::atomic<bool> done{false};
  };

  void CaptureLoop();
  void ExtractLoop(ExtractWorker& worker);
  void LocateLoop();
  void PublishLoop();
  // The worker for the frame numbered `number`: its turn when lossless; under newest-wins an
  // idle one if there is one, so that a slow worker does not cost frames.
  ExtractWorker& WorkerFor(std::uint64_t number);
  // Hands a frame to a queue under the drop policy, counting evictions against `next`.
  void Forward(Frame* frame, Ring& ring, Stage next);
  // Waits for a frame from `ring`; nullptr once `upstream_done` and the ring is empty.
  Frame* Next(Ring& ring, const std::atomic<bool>& upstream_done);
  // Locate's input: the extracted frames back in capture order; nullptr at the end.
  Frame* NextExtracted();
  void Drop(Frame* frame, Stage before);
  void Begin(Stage stage, const Frame& frame, std::atomic<std::int64_t>* busy_since);
  void End(Stage stage, std::atomic<std::int64_t>* busy_since);

  PipelineOptions options_;
  FrameSource* source_;
  std::vector<std::unique_ptr<ExtractStage>> extract_;
  std::unique_ptr<LocateStage> locate_;
  PoseSink* sink_;
  std::unique_ptr<FramePool> pool_;
  std::vector<std::unique_ptr<ExtractWorker>> workers_;
  EventCount extracted_;  // a worker finished a frame (or ended): locate looks again
  Ring to_publish_;
  // Locate's own: frames taken from the workers, waiting in capture order (newest-wins).
  std::vector<Frame*> waiting_;
  std::uint64_t next_to_locate_ = 0;  // the number locate expects next
  std::array<StageState, kNumStages> stages_;
  std::atomic<std::uint64_t> pool_exhausted_{0};
  std::atomic<bool> stop_{false};
  std::atomic<bool> capture_done_{false}, locate_done_{false};
  std::atomic<int> extract_running_{0};
  std::atomic<bool> finished_{false};
  std::vector<std::thread> threads_;
  bool started_ = false;
};

}  // namespace sextant
