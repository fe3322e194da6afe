// One buffer of the fake camera, shared by its two halves (fake_v4l2_device.cc: the controls;
// fake_v4l2_streaming.cc: the buffer queue and the frames).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>

#include "sextant/fake_camera/fake_v4l2_device.h"

namespace sextant {

struct FakeV4l2Device::Buffer {
  enum class State : std::uint8_t { kUser, kQueued, kDone };
  std::unique_ptr<std::uint8_t[]> memory;
  std::size_t length = 0;
  std::uint32_t offset = 0;  // the mmap cookie QUERYBUF reports
  State state = State::kUser;
  std::uint64_t order = 0;  // queue order while queued, fill order while done
  int maps = 0;
  std::uint32_t bytesused = 0, flags = 0, sequence = 0;
  std::int64_t timestamp_ns = 0;
  std::uint64_t frame_number = 0;
};

}  // namespace sextant
