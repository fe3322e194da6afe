// A rig's frames grouped into frame sets by capture time: the frames of its cameras taken
// within a window of each other are solved together as one body pose. Only bookkeeping of
// stamps and slot numbers (the frames' data stays with the caller), fixed-size, allocation-free
// after construction: it runs on the rig's per-frame path.
//
// The rule (docs/daemon.md, "Rig mode"):
//  - A set opens with the oldest frame not yet in a set (its stamp is the set's stamp).
//  - Each camera's oldest waiting frame within `window` of the set's stamp joins it.
//  - The set is ready when every camera has joined, or has a waiting frame later than the
//    window (it has no frame for this set: its frames come in order) or has ended, or when
//    `max_wait` has passed since the set's first frame arrived (a camera late or gone). A set
//    is solved with the cameras it has.
//  - A frame older than the window of the last set given out is too late: it is refused
//    (counted as late for its camera), since its set is already solved.
//  - A camera that runs ahead keeps at most `queue` frames; the oldest is then given up.
#pragma once

#include <array>
#include <cstdint>

#include "sextant/localize/generalized_pose.h"  // kMaxRigCameras

namespace sextant {

struct FrameSetOptions {
  int cameras = 2;                     // 1..kMaxRigCameras
  std::int64_t window_ns = 5'000'000;  // frames this close in capture time are one set
  std::int64_t max_wait_ns = 50'000'000;
  int queue = 4;  // frames waiting per camera, 1..kMaxQueue
  static constexpr int kMaxQueue = 16;
  void Check() const;  // throws InputError naming the field
};

// One set: for each camera the slot of its frame, or kNoFrame.
struct FrameSet {
  static constexpr std::uint32_t kNoFrame = 0xffffffffu;
  std::int64_t stamp_ns = 0;  // the set's (its first frame's) capture time
  std::array<std::uint32_t, kMaxRigCameras> slots{};
  int frames = 0;          // cameras with a frame in it
  bool timed_out = false;  // given out after max_wait with a camera still missing
};

struct FrameSetCounters {
  std::uint64_t sets = 0;
  std::uint64_t complete = 0;                           // with every camera
  std::array<std::uint64_t, kMaxRigCameras> missing{};  // sets without this camera
  std::array<std::uint64_t, kMaxRigCameras> late{};     // its frames refused as too late
  std::array<std::uint64_t, kMaxRigCameras> evicted{};  // given up while it ran ahead
};

class FrameSetAssembler {
 public:
  explicit FrameSetAssembler(const FrameSetOptions& options);

  enum class Added : std::uint8_t {
    kQueued,
    kLate,     // refused: the caller frees `slot`
    kEvicted,  // queued, and the camera's oldest frame given up: the caller frees *evicted
  };
  // A frame of `camera` (frames of one camera come in capture order) with its capture stamp,
  // arriving at `now_ns` (monotonic).
  Added Add(int camera, std::int64_t stamp_ns, std::uint32_t slot, std::int64_t now_ns,
            std::uint32_t* evicted);
  // The next set that is ready at `now_ns`, by the rule above; false when none is.
  bool Take(std::int64_t now_ns, FrameSet* set);
  // Every frame still waiting, as sets, in order (at the end of the streams).
  bool Flush(FrameSet* set);
  // The camera's stream has ended: no set waits for it any more.
  void End(int camera) { ended_[static_cast<std::size_t>(camera)] = true; }

  const FrameSetCounters& counters() const { return counters_; }

 private:
  struct Waiting {
    std::int64_t stamp_ns, arrived_ns;
    std::uint32_t slot;
  };
  struct Queue {
    std::array<Waiting, FrameSetOptions::kMaxQueue> items{};
    int head = 0, size = 0;
    const Waiting& front() const { return items[static_cast<std::size_t>(head)]; }
  };
  bool Form(std::int64_t now_ns, bool flush, FrameSet* set);
  Waiting Pop(int camera);

  FrameSetOptions options_;
  std::array<Queue, kMaxRigCameras> queues_{};
  std::array<bool, kMaxRigCameras> ended_{};
  bool any_given_ = false;
  std::int64_t last_stamp_ns_ = 0;  // of the last set given out
  FrameSetCounters counters_;
};

}  // namespace sextant
