// A fake UVC camera at the ioctl level, for tests and for the daemon's fault tests on machines
// without a camera (the config selects it with a "fake:" device string, device_string.h). It offers
// formats and sizes, honours S_FMT, S_PARM, REQBUFS, QUERYBUF, QBUF, DQBUF, STREAMON and STREAMOFF,
// owns the memory it hands out through Mmap, fills buffers from a frame generator in the negotiated
// format (GREY, YUYV, MJPEG via turbojpeg) with sequence numbers and MONOTONIC timestamps at the
// negotiated rate, and can be unplugged: every call then fails with ENODEV, Open with ENOENT.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <opencv2/core/types.hpp>
#include <string>
#include <vector>

#include "sextant/capture/v4l2_device.h"
#include "sextant/fake_camera/frame_generators.h"

namespace sextant {
namespace internal {
class FakeFrameWriter;  // src/frame_writer.h
}  // namespace internal

struct FakeV4l2Format {
  std::uint32_t fourcc = 0;     // V4L2_PIX_FMT_GREY, _YUYV, _MJPEG or _RGB24
  std::vector<cv::Size> sizes;  // discrete frame sizes; S_FMT picks the nearest
};

struct FakeV4l2Options {
  FrameGenerator generator;             // required
  std::vector<FakeV4l2Format> formats;  // in ENUM_FMT order; empty: YUYV and MJPEG (like a
                                        // UVC webcam) at the generator's frame-0 size
  double max_fps = 120;                 // S_PARM clamps the rate to [1, max_fps]
  bool paced = true;    // frames become due at the negotiated rate (late readers lose frames
                        // as with a real camera); false: a frame is ready whenever a buffer is
                        // queued, stamped with the current time (fast tests)
  int row_padding = 0;  // extra bytes per line for GREY, YUYV and RGB3 (bytesperline > width)
  int jpeg_quality = 90;
  int max_buffers = 8;  // REQBUFS gives between 2 and this many
  // Unplug when frame `unplug_at_frame` (counted since creation) is due; -1 = never. The device
  // comes back after unplug_ms, or on Replug() when unplug_ms is 0. With unplug_every > 0 it
  // unplugs again every that many frames (soak runs); otherwise once.
  std::int64_t unplug_at_frame = -1;
  int unplug_ms = 0;
  std::int64_t unplug_every = 0;
  // Frames (counted since creation) delivered damaged: MJPEG truncated and overwritten in the
  // middle, other formats flagged V4L2_BUF_FLAG_ERROR.
  std::vector<std::uint64_t> corrupt_frames;

  void Check() const;  // throws InputError naming the bad field (fake.<field>)
};

// What the fake has seen; read it from the thread that drives the device.
struct FakeV4l2Stats {
  std::uint64_t opens = 0, failed_opens = 0, closes = 0;
  std::uint64_t frames_produced = 0;  // frame numbers used (delivered or dropped)
  std::uint64_t frames_dropped = 0;   // due while no buffer was queued
  std::uint64_t qbuf = 0, dqbuf = 0;  // successful calls
  int buffers = 0;                    // allocated by REQBUFS
  int queued = 0, done = 0;           // now: waiting to be filled, filled and not dequeued
  int mapped = 0;                     // mmaps not yet unmapped
  bool streaming = false;
  std::uint32_t pixel_format = 0;
  int width = 0, height = 0, bytesperline = 0;
  double fps = 0;
  std::uint64_t last_sequence = 0;      // of the last dequeued buffer
  std::int64_t last_timestamp_ns = 0;   // its MONOTONIC timestamp
  std::uint64_t last_frame_number = 0;  // its generator index
};

class FakeV4l2Device final : public V4l2Device {
 public:
  explicit FakeV4l2Device(FakeV4l2Options options);  // throws InputError (options.Check())
  ~FakeV4l2Device() override;
  FakeV4l2Device(const FakeV4l2Device&) = delete;
  FakeV4l2Device& operator=(const FakeV4l2Device&) = delete;

  int Open(const std::string& path) override;
  void Close() override;
  int Ioctl(unsigned long request, void* arg) override;
  int Mmap(std::size_t length, std::int64_t offset, void** address) override;
  int Munmap(void* address, std::size_t length) override;  // always works, as after an unplug
  int Poll(int timeout_ms, bool* readable) override;

  // Callable from any thread. The open file stays dead after a replug, as a real one would:
  // the user must close and open again.
  void Unplug(int replug_after_ms = 0);  // 0 = until Replug()
  void Replug();
  bool unplugged() const;

  const FakeV4l2Stats& stats() const { return stats_; }

 private:
  struct Buffer;
  bool SessionDead() const;
  int StreamOn();
  void StreamOff();
  std::int64_t NextDueNs() const;  // MONOTONIC time frame stream_frame_ is due when paced
  void Produce(std::int64_t now_ns, bool one_now);
  void Fill(Buffer* buffer, std::uint64_t frame_number, std::int64_t timestamp_ns);
  int SetFormat(void* format, bool apply);
  int RequestBuffers(void* request);
  int QueueBuffer(void* buffer);
  int DequeueBuffer(void* buffer);
  int QueryBuffer(void* buffer) const;
  void FreeBuffers();

  FakeV4l2Options options_;
  FakeV4l2Stats stats_;
  bool open_ = false;
  std::uint64_t session_ = 0;
  std::atomic<std::uint64_t> kill_generation_{0};  // an unplug kills the session opened before
  std::atomic<bool> unplugged_{false};
  std::atomic<std::int64_t> replug_at_ns_{0};  // 0 = only Replug()
  std::int64_t next_unplug_frame_ = -1;        // -1: no more unplugs

  std::uint32_t pixel_format_ = 0;
  int width_ = 0, height_ = 0, bytesperline_ = 0;
  std::size_t sizeimage_ = 0;
  double fps_ = 30;

  std::vector<std::unique_ptr<Buffer>> buffers_;
  std::vector<std::unique_ptr<Buffer>> retired_;  // freed while still mapped
  std::uint64_t queue_order_ = 0;
  std::int64_t stream_start_ns_ = 0;
  std::uint64_t stream_frame_ = 0;  // V4L2 sequence of the next frame
  std::uint64_t next_frame_ = 0;    // generator index of the next frame
  std::unique_ptr<internal::FakeFrameWriter> writer_;
};

}  // namespace sextant
