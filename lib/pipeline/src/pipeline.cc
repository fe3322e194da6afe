#include "sextant/pipeline/pipeline.h"

#include <fmt/format.h>

#include <algorithm>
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
    throw InputError("queue_capacity must be in [1, 64]");
  }
  if (extract_workers < 1 || extract_workers > kMaxExtractWorkers) {
    throw InputError(fmt::format("extract_workers must be in [1, {}]", kMaxExtractWorkers));
  }
  if (extract_threads < 1 || extract_threads > kMaxExtractWorkers) {
    throw InputError(fmt::format("extract_threads must be in [1, {}]", kMaxExtractWorkers));
  }
  if (max_keypoints < 16 || max_keypoints > 1 << 20) {
    throw InputError("max_keypoints must be in [16, 1048576]");
  }
  if (stall_timeout_ms < 100 || stall_timeout_ms > 600000) {
    throw InputError("stall_timeout_ms must be in [100, 600000]");
  }
}

namespace {

int Index(Stage stage) { return static_cast<int>(stage); }

std::size_t Capacity(const PipelineOptions& options) {
  return std::bit_ceil(static_cast<std::size_t>(options.queue_capacity));
}

// Every queue full (each worker's input and output, locate's waiting frames, publish's
// queue), one frame in each thread, one being evicted by each producer, one spare.
std::size_t PoolSize(const PipelineOptions& options) {
  const auto workers = static_cast<std::size_t>(options.extract_workers);
  return (2 * workers + 2) * Capacity(options) + 2 * workers + 4;
}

}  // namespace

Pipeline::Pipeline(const PipelineOptions& options, FrameSource* source,
                   std::vector<std::unique_ptr<ExtractStage>> extract,
                   std::unique_ptr<LocateStage> locate, PoseSink* sink)
    : options_((options.Check(), options)),
      source_(source),
      extract_(std::move(extract)),
      locate_(std::move(locate)),
      sink_(sink),
      pool_(std::make_unique<FramePool>(PoolSize(options), source->width(), source->height(),
                                        static_cast<std::size_t>(options.max_keypoints))),
      to_publish_(Capacity(options)) {
  if (extract_.size() != static_cast<std::size_t>(options_.extract_workers) ||
      std::find(extract_.begin(), extract_.end(), nullptr) != extract_.end()) {
    throw InputError(fmt::format("the pipeline needs {} extract stages (one per worker), got {}",
                                 options_.extract_workers, extract_.size()));
  }
  for (std::unique_ptr<ExtractStage>& stage : extract_) {
    workers_.push_back(std::make_unique<ExtractWorker>(Capacity(options_)));
    workers_.back()->stage = stage.get();
  }
  waiting_.reserve(PoolSize(options_));
}

Pipeline::~Pipeline() { Stop(); }

void Pipeline::Start() {
  if (started_) return;
  started_ = true;
  extract_running_.store(static_cast<int>(workers_.size()), std::memory_order_release);
  threads_.emplace_back([this] { PublishLoop(); });
  threads_.emplace_back([this] { LocateLoop(); });
  for (std::unique_ptr<ExtractWorker>& worker : workers_) {
    threads_.emplace_back([this, w = worker.get()] { ExtractLoop(*w); });
  }
  threads_.emplace_back([this] { CaptureLoop(); });
}

void Pipeline::Stop() {
  stop_.store(true, std::memory_order_release);
  // Capture ends first, then each stage drops what its queue still holds and ends in order; the
  // frames already located are published.
  for (std::thread& thread : threads_) {
    if (thread.joinable()) thread.join();
  }
}

void Pipeline::Begin(Stage stage, const Frame& frame, std::atomic<std::int64_t>* busy_since) {
  busy_since->store(MonotonicNs(), std::memory_order_release);
  if (options_.before_stage) options_.before_stage(stage, frame);
}

void Pipeline::End(Stage stage, std::atomic<std::int64_t>* busy_since) {
  StageState& state = stages_[Index(stage)];
  const std::int64_t since = busy_since->exchange(0, std::memory_order_acq_rel);
  state.busy_ns.fetch_add(MonotonicNs() - since, std::memory_order_relaxed);
  state.processed.fetch_add(1, std::memory_order_release);
}

void Pipeline::Drop(Frame* frame, Stage before) {
  stages_[Index(before)].dropped.fetch_add(1, std::memory_order_relaxed);
  pool_->Release(frame);
}

void Pipeline::Forward(Frame* frame, Ring& ring, Stage next) {
  if (options_.policy == DropPolicy::kNewestWins) {
    Frame* evicted = nullptr;
    if (ring.PushEvictOldest(frame, &evicted)) Drop(evicted, next);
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

Pipeline::ExtractWorker& Pipeline::WorkerFor(std::uint64_t number) {
  const std::size_t count = workers_.size();
  if (options_.policy == DropPolicy::kLossless || count == 1) return *workers_[number % count];
  for (std::size_t i = 0; i < count; ++i) {
    ExtractWorker& worker = *workers_[(number + i) % count];
    if (worker.in.size() == 0 && worker.busy_since_ns.load(std::memory_order_acquire) == 0) {
      return worker;
    }
  }
  for (std::size_t i = 0; i < count; ++i) {
    ExtractWorker& worker = *workers_[(number + i) % count];
    if (worker.in.size() == 0) return worker;
  }
  return *workers_[number % count];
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
    state.busy_since_ns.store(MonotonicNs(), std::memory_order_release);
    const ReadStatus status = source_->Read(&frame->gray, &frame->stamp);
    if (status != ReadStatus::kFrame) {
      state.busy_since_ns.store(0, std::memory_order_release);
      if (status == ReadStatus::kEndOfStream) break;
      continue;
    }
    frame->number = number++;
    frame->times = StageTimes{};
    if (options_.before_stage) options_.before_stage(Stage::kCapture, *frame);
    End(Stage::kCapture, &state.busy_since_ns);
    Forward(frame, WorkerFor(frame->number).in, Stage::kExtract);
    frame = nullptr;
  }
  if (frame != nullptr) pool_->Release(frame);
  capture_done_.store(true, std::memory_order_release);
  for (std::unique_ptr<ExtractWorker>& worker : workers_) worker->in.Wake();
}

void Pipeline::ExtractLoop(ExtractWorker& worker) {
  while (Frame* frame = Next(worker.in, capture_done_)) {
    // A stop ends the run: frames not yet worked on are dropped, not drained, so that a stop
    // costs at most the frame each stage holds.
    if (stop_.load(std::memory_order_acquire)) {
      Drop(frame, Stage::kExtract);
      continue;
    }
    Begin(Stage::kExtract, *frame, &worker.busy_since_ns);
    worker.stage->Process(frame);
    End(Stage::kExtract, &worker.busy_since_ns);
    Forward(frame, worker.out, Stage::kLocate);
    extracted_.Signal();
  }
  worker.done.store(true, std::memory_order_release);
  extract_running_.fetch_sub(1, std::memory_order_acq_rel);
  worker.out.Wake();
  extracted_.Signal();
}

Frame* Pipeline::NextExtracted() {
  Frame* frame = nullptr;
  if (options_.policy == DropPolicy::kLossless) {
    // Frame n went to worker n % workers, and numbers have no gaps: wait for exactly that one.
    ExtractWorker& worker = *workers_[next_to_locate_ % workers_.size()];
    while (true) {
      const std::uint32_t seen = worker.out.Events();
      if (worker.out.TryPop(&frame)) break;
      if (worker.done.load(std::memory_order_acquire)) {
        if (worker.out.TryPop(&frame)) break;
        return nullptr;  // that worker got no frame n: the stream ended before it
      }
      worker.out.Wait(seen);
    }
    ++next_to_locate_;
    return frame;
  }
  // Newest wins: take whatever the workers finished, in capture order; a frame older than one
  // already located is of no use to tracking, and beyond the queue's capacity the oldest go.
  const std::size_t capacity = Capacity(options_);
  while (true) {
    const std::uint32_t seen = extracted_.Events();
    const bool all_done = extract_running_.load(std::memory_order_acquire) == 0;
    for (std::unique_ptr<ExtractWorker>& worker : workers_) {
      while (worker->out.TryPop(&frame)) {
        if (frame->number < next_to_locate_) {
          Drop(frame, Stage::kLocate);
          continue;
        }
        const auto at =
            std::upper_bound(waiting_.begin(), waiting_.end(), frame,
                             [](const Frame* a, const Frame* b) { return a->number < b->number; });
        waiting_.insert(at, frame);
      }
    }
    while (waiting_.size() > capacity) {
      Drop(waiting_.front(), Stage::kLocate);
      waiting_.erase(waiting_.begin());
    }
    if (!waiting_.empty()) {
      frame = waiting_.front();
      waiting_.erase(waiting_.begin());
      next_to_locate_ = frame->number + 1;
      return frame;
    }
    if (all_done) return nullptr;
    extracted_.Wait(seen);
  }
}

void Pipeline::LocateLoop() {
  StageState& state = stages_[Index(Stage::kLocate)];
  while (Frame* frame = NextExtracted()) {
    if (stop_.load(std::memory_order_acquire)) {
      Drop(frame, Stage::kLocate);
      continue;
    }
    Begin(Stage::kLocate, *frame, &state.busy_since_ns);
    locate_->Process(frame);
    End(Stage::kLocate, &state.busy_since_ns);
    Forward(frame, to_publish_, Stage::kPublish);
  }
  locate_->Ended();
  // A stop leaves gaps: when a worker dropped frame n, the lossless order ends there, though
  // another worker may still finish n + 1. Whatever the workers still hand over is dropped, so
  // that every captured frame is published or counted.
  for (std::unique_ptr<ExtractWorker>& worker : workers_) {
    while (true) {
      const std::uint32_t seen = worker->out.Events();
      Frame* frame = nullptr;
      if (worker->out.TryPop(&frame)) {
        Drop(frame, Stage::kLocate);
        continue;
      }
      if (worker->done.load(std::memory_order_acquire)) {
        if (worker->out.TryPop(&frame)) {
          Drop(frame, Stage::kLocate);
          continue;
        }
        break;
      }
      worker->out.Wait(seen);
    }
  }
  locate_done_.store(true, std::memory_order_release);
  to_publish_.Wake();
}

void Pipeline::PublishLoop() {
  StageState& state = stages_[Index(Stage::kPublish)];
  while (Frame* frame = Next(to_publish_, locate_done_)) {
    Begin(Stage::kPublish, *frame, &state.busy_since_ns);
    frame->times.publish_ns = MonotonicNs();
    sink_->Publish(*frame);
    End(Stage::kPublish, &state.busy_since_ns);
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
  auto stalled = [&](const std::atomic<std::int64_t>& busy_since) {
    const std::int64_t since = busy_since.load(std::memory_order_acquire);
    return since != 0 && now_ns - since > limit;
  };
  for (int i = 0; i < kNumStages; ++i) {
    if (stalled(stages_[i].busy_since_ns)) return static_cast<Stage>(i);
    if (static_cast<Stage>(i) != Stage::kExtract) continue;
    for (const std::unique_ptr<ExtractWorker>& worker : workers_) {
      if (stalled(worker->busy_since_ns)) return Stage::kExtract;
    }
  }
  return std::nullopt;
}

std::vector<Stage> Pipeline::Unfinished() const {
  std::vector<Stage> running;
  if (!started_) return running;
  if (!capture_done_.load(std::memory_order_acquire)) running.push_back(Stage::kCapture);
  if (extract_running_.load(std::memory_order_acquire) > 0) running.push_back(Stage::kExtract);
  if (!locate_done_.load(std::memory_order_acquire)) running.push_back(Stage::kLocate);
  if (!finished_.load(std::memory_order_acquire)) running.push_back(Stage::kPublish);
  return running;
}

}  // namespace sextant
