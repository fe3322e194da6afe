#include "sextant/pipeline/frame_sets.h"

#include <fmt/format.h>

#include <limits>

#include "sextant/core/error.h"

namespace sextant {

void FrameSetOptions::Check() const {
  if (cameras < 1 || cameras > static_cast<int>(kMaxRigCameras)) {
    throw InputError(fmt::format("cameras: {} is not 1..{}", cameras, kMaxRigCameras));
  }
  if (window_ns < 0) throw InputError("sync_window_ms: must be >= 0");
  if (max_wait_ns < 0) throw InputError("max_wait_ms: must be >= 0");
  if (queue < 1 || queue > kMaxQueue) {
    throw InputError(fmt::format("queue: {} is not 1..{}", queue, kMaxQueue));
  }
}

FrameSetAssembler::FrameSetAssembler(const FrameSetOptions& options) : options_(options) {
  options_.Check();
}

FrameSetAssembler::Added FrameSetAssembler::Add(int camera, std::int64_t stamp_ns,
                                                std::uint32_t slot, std::int64_t now_ns,
                                                std::uint32_t* evicted) {
  const auto c = static_cast<std::size_t>(camera);
  // Its set is solved already: a frame this late would only shift the pose back in time.
  if (any_given_ && stamp_ns <= last_stamp_ns_ + options_.window_ns) {
    ++counters_.late[c];
    return Added::kLate;
  }
  Queue& q = queues_[c];
  Added result = Added::kQueued;
  if (q.size == options_.queue) {
    *evicted = Pop(camera).slot;
    ++counters_.evicted[c];
    result = Added::kEvicted;
  }
  const int at = (q.head + q.size) % FrameSetOptions::kMaxQueue;
  q.items[static_cast<std::size_t>(at)] = {stamp_ns, now_ns, slot};
  ++q.size;
  return result;
}

FrameSetAssembler::Waiting FrameSetAssembler::Pop(int camera) {
  Queue& q = queues_[static_cast<std::size_t>(camera)];
  const Waiting w = q.front();
  q.head = (q.head + 1) % FrameSetOptions::kMaxQueue;
  --q.size;
  return w;
}

bool FrameSetAssembler::Take(std::int64_t now_ns, FrameSet* set) {
  return Form(now_ns, false, set);
}

bool FrameSetAssembler::Flush(FrameSet* set) { return Form(0, true, set); }

bool FrameSetAssembler::Form(std::int64_t now_ns, bool flush, FrameSet* set) {
  // The set opens with the oldest waiting frame.
  int first = -1;
  for (int c = 0; c < options_.cameras; ++c) {
    const Queue& q = queues_[static_cast<std::size_t>(c)];
    if (q.size > 0 &&
        (first < 0 ||
         q.front().stamp_ns < queues_[static_cast<std::size_t>(first)].front().stamp_ns)) {
      first = c;
    }
  }
  if (first < 0) return false;
  const Waiting& opener = queues_[static_cast<std::size_t>(first)].front();
  const std::int64_t stamp = opener.stamp_ns;
  bool decided = true;  // every camera joins, or shows it has no frame for this set
  bool complete = true;
  for (int c = 0; c < options_.cameras; ++c) {
    const Queue& q = queues_[static_cast<std::size_t>(c)];
    if (q.size > 0 && q.front().stamp_ns <= stamp + options_.window_ns) continue;
    complete = false;
    if (q.size == 0 && !ended_[static_cast<std::size_t>(c)]) decided = false;  // it may come
  }
  const bool timed_out = !decided && now_ns - opener.arrived_ns >= options_.max_wait_ns;
  if (!decided && !timed_out && !flush) return false;

  set->stamp_ns = stamp;
  set->frames = 0;
  set->timed_out = timed_out;
  set->slots.fill(FrameSet::kNoFrame);
  for (int c = 0; c < options_.cameras; ++c) {
    const auto i = static_cast<std::size_t>(c);
    const Queue& q = queues_[i];
    if (q.size > 0 && q.front().stamp_ns <= stamp + options_.window_ns) {
      set->slots[i] = Pop(c).slot;
      ++set->frames;
    } else {
      ++counters_.missing[i];
    }
  }
  ++counters_.sets;
  counters_.complete += complete;
  any_given_ = true;
  last_stamp_ns_ = stamp;
  return true;
}

}  // namespace sextant
