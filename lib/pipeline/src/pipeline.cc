#include "sextant/pipeline/pipeline.h"

#include <chrono>
#include <utility>

#include "sextant/core/error.h"

namespace sextant {

std::string_view StageName(Stage stage) {
  switch (stage) {
    case Stage::kCapture:
      return "capture";
    case Stage::kExtract:
      return "extract";
    case Stage::kLocate:
      return "locate";
    case Stage::kPublish:
      return "publish";
  }
  return "unknown";
}

void PipelineOptions::Check() const {
  if (queue_capacity < 1 || queue_capacity > 64) {
    throw InputError("pipeline.queue_capacity must be in [1, 64]");
  }
  if (max_keypoints < 16 || max_keypoints > 1 << 20) {
    throw InputError("pipeline.max_keypoints must be in [16, 1048576]");
  }
  if (stall_timeout_ms < 100 || stall_timeout_ms > 600000) {
    throw InputError("pipeline.stall_timeout_ms must be in [100, 600000]");
  }
}

namespace {

int Index(Stage stage) { return static_cast<int>(stage); }

// Every queue full, one frame in each stage, one being evicted, one spare.
std::size_t PoolSize(const PipelineOptions& options) {
  return 3 * std::bit_ceil(static_cast<std::size_t>(options.queue_capacity)) + kNumStages + 2;
}

}  // namespace

Pipeline::Pipeline(const PipelineOptions& options, FrameSource* source,
                   std::unique_ptr<ExtractStage> extract, std::unique_ptr<LocateStage> locate,
                   PoseSink* sink)
    : options_((options.Check(), options)),
      source_(source),
      extract_(std::move(extract)),
      locate_(std::move(locate)),
      sink_(sink),
      pool_(std::make_unique<FramePool>(PoolSize(options), source->width(), source->height(),
                                        static_cast<std::size_t>(options.max_keypoints))),
      to_extract_(static_cast<std::size_t>(options.queue_capacity)),
      to_locate_(static_cast<std::size_t>(options.queue_capacity)),
      to_publish_(static_cast<std::size_t>(options.queue_capacity)) {}

Pipeline::~Pipeline() { Stop(); }

void Pipeline::Start() {
  if (started_) return;
  started_ = true;
  threads_[Index(Stage::kPublish)] = std::thread([this] { PublishLoop(); });
  threads_[Index(Stage::kLocate)] = std::thread([this] { LocateLoop(); });
  threads_[Index(Stage::kExtract)] = std::thread([this] { ExtractLoop(); });
  threads_[Index(Stage::kCapture)] = std::thread([this] { CaptureLoop(); });
}

void Pipeline::Stop() {
  stop_.store(true, std::memory_order_release);
  // Capture first, then each stage drains its queue and ends in order.
  for (std::thread& thread : threads_) {
    if (thread.joinable()) thread.join();
  }
}

void Pipeline::Begin(Stage stage, const Frame& frame) {
  stages_[Index(stage)].busy_since_ns.store(MonotonicNowNs(), std::memory_order_release);
  if (options_.before_stage) options_.before_stage(stage, frame);
}

void Pipeline::End(Stage stage) {
  StageState& state = stages_[Index(stage)];
  const std::int64_t since = state.busy_since_ns.exchange(0, std::memory_order_acq_rel);
  state.busy_ns.fetch_add(MonotonicNowNs() - since, std::memory_order_relaxed);
  state.processed.fetch_add(1, std::memory_order_release);
}

void Pipeline::Forward(Frame* frame, Ring& ring, Stage next) {
  if (options_.policy == DropPolicy::kNewestWins) {
    Frame* evicted = nullptr;
    if (ring.PushEvictOldest(frame, &evicted)) {
      stages_[Index(next)].dropped.fetch_add(1, std::memory_order_relaxed);
      pool_->Release(evicted);
    }
    return;
  }
  while (true) {
    const std::uint32_t seen = ring.Events();
    if (ring.TryPush(frame)) return;
    ring.Wait(seen);
  }
}

Frame* Pipeline::Next(Ring& ring, const std::atomic<bool>& upstream_done) {
  while (true) {
    const std::uint32_t seen = ring.Events();
    Frame* frame = nullptr;
    if (ring.TryPop(&frame)) return frame;
    if (upstream_done.load(std::memory_order_acquire)) {
      return ring.TryPop(&frame) ? frame : nullptr;
    }
    ring.Wait(seen);
  }
}

void Pipeline::CaptureLoop() {
  StageState& state = stages_[Index(Stage::kCapture)];
  Frame* frame = nullptr;
  std::uint64_t number = 0;
  while (!stop_.load(std::memory_order_acquire)) {
    if (frame == nullptr) frame = pool_->Acquire();
    if (frame == nullptr) {
      // Cannot happen with the pool sized for every queue; kept as a counted safety net.
      pool_exhausted_.fetch_add(1, std::memory_order_relaxed);
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      continue;
    }
    state.busy_since_ns.store(MonotonicNowNs(), std::memory_order_release);
    const ReadStatus status = source_->Read(&frame->gray, &frame->stamp);
    if (status != ReadStatus::kFrame) {
      state.busy_since_ns.store(0, std::memory_order_release);
      if (status == ReadStatus::kEndOfStream) break;
      continue;
    }
    frame->number = number++;
    frame->times = StageTimes{};
    if (options_.before_stage) options_.before_stage(Stage::kCapture, *frame);
    End(Stage::kCapture);
    Forward(frame, to_extract_, Stage::kExtract);
    frame = nullptr;
  }
  if (frame != nullptr) pool_->Release(frame);
  capture_done_.store(true, std::memory_order_release);
  to_extract_.Wake();
}

void Pipeline::ExtractLoop() {
  while (Frame* frame = Next(to_extract_, capture_done_)) {
    Begin(Stage::kExtract, *frame);
    extract_->Process(frame);
    End(Stage::kExtract);
    Forward(frame, to_locate_, Stage::kLocate);
  }
  extract_done_.store(true, std::memory_order_release);
  to_locate_.Wake();
}

void Pipeline::LocateLoop() {
  while (Frame* frame = Next(to_locate_, extract_done_)) {
    Begin(Stage::kLocate, *frame);
    locate_->Process(frame);
    End(Stage::kLocate);
    Forward(frame, to_publish_, Stage::kPublish);
  }
  locate_done_.store(true, std::memory_order_release);
  to_publish_.Wake();
}

void Pipeline::PublishLoop() {
  while (Frame* frame = Next(to_publish_, locate_done_)) {
    Begin(Stage::kPublish, *frame);
    frame->times.publish_ns = MonotonicNowNs();
    sink_->Publish(*frame);
    End(Stage::kPublish);
    pool_->Release(frame);
  }
  finished_.store(true, std::memory_order_release);
}

PipelineCounters Pipeline::Counters() const {
  PipelineCounters counters;
  for (int i = 0; i < kNumStages; ++i) {
    counters.stages[i].processed = stages_[i].processed.load(std::memory_order_acquire);
    counters.stages[i].dropped = stages_[i].dropped.load(std::memory_order_relaxed);
    counters.stages[i].busy_ms = static_cast<double>(stages_[i].busy_ns.load()) * 1e-6;
  }
  const SourceCounters source = source_->counters();
  counters.read_skipped = source.skipped_corrupt + source.skipped_missing + source.skipped_size;
  counters.pool_exhausted = pool_exhausted_.load(std::memory_order_relaxed);
  // Frames the capture stage never got to: no free buffer, or a replay catching up.
  counters.stages[Index(Stage::kCapture)].dropped = counters.pool_exhausted + source.skipped_late;
  return counters;
}

std::optional<Stage> Pipeline::Stalled(std::int64_t now_ns) const {
  const std::int64_t limit = static_cast<std::int64_t>(options_.stall_timeout_ms) * 1000000;
  for (int i = 0; i < kNumStages; ++i) {
    const std::int64_t since = stages_[i].busy_since_ns.load(std::memory_order_acquire);
    if (since != 0 && now_ns - since > limit) return static_cast<Stage>(i);
  }
  return std::nullopt;
}

std::vector<Stage> Pipeline::Unfinished() const {
  std::vector<Stage> running;
  if (!started_) return running;
  const std::array<const std::atomic<bool>*, kNumStages> done = {&capture_done_, &extract_done_,
                                                                 &locate_done_, &finished_};
  for (int i = 0; i < kNumStages; ++i) {
    if (!done[i]->load(std::memory_order_acquire)) running.push_back(static_cast<Stage>(i));
  }
  return running;
}

}  // namespace sextant
