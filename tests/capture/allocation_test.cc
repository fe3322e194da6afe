// The per-frame path allocates nothing: every allocation in the process is counted (global
// operator new, and malloc and friends interposed over glibc's), and must not move over 100
// frames once the output image exists. Its own executable, so the hooks touch no other test.
#include <gtest/gtest.h>
#include <linux/videodev2.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <new>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <vector>

#include "sextant/capture/replay.h"
#include "sextant/capture/v4l2.h"
#include "sextant/fake_camera/fake_v4l2_device.h"
#include "sextant/testing/data.h"
#include "sextant/testing/frames.h"

namespace {

std::atomic<long> g_allocations{0};

void CountAllocation() { g_allocations.fetch_add(1, std::memory_order_relaxed); }

}  // namespace

void* operator new(std::size_t size) {
  CountAllocation();
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  CountAllocation();
  return std::malloc(size == 0 ? 1 : size);
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  return operator new(size, std::nothrow);
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

// cv::Mat and C libraries allocate with malloc, not new: interpose it too, except under a
// sanitizer, which owns malloc itself (then only operator new is counted).
#if defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define SEXTANT_UNDER_SANITIZER 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__) || \
    defined(SEXTANT_UNDER_SANITIZER)
constexpr bool kCountsMalloc = false;
#else
constexpr bool kCountsMalloc = true;
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void* __libc_memalign(std::size_t alignment, std::size_t size);
void __libc_free(void* p);

void* malloc(std::size_t size) noexcept {
  CountAllocation();
  return __libc_malloc(size);
}
void* calloc(std::size_t count, std::size_t size) noexcept {
  CountAllocation();
  return __libc_calloc(count, size);
}
void* realloc(void* p, std::size_t size) noexcept {
  CountAllocation();
  return __libc_realloc(p, size);
}
void free(void* p) noexcept { __libc_free(p); }
void* memalign(std::size_t alignment, std::size_t size) noexcept {
  CountAllocation();
  return __libc_memalign(alignment, size);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) noexcept {
  CountAllocation();
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t size) noexcept {
  CountAllocation();
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}
}
#endif

namespace sextant {
namespace {

// Allocations made while reading `frames` frames after a warm-up; every status must be kFrame
// and the image must keep its buffer.
long AllocationsOver(FrameSource* source, int frames) {
  cv::Mat gray;
  FrameStamp stamp;
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(source->Read(&gray, &stamp), ReadStatus::kFrame);
  }
  const void* data = gray.data;
  std::vector<ReadStatus> statuses(static_cast<std::size_t>(frames));  // before counting
  const long before = g_allocations.load();
  for (int i = 0; i < frames; ++i)
    statuses[static_cast<std::size_t>(i)] = source->Read(&gray, &stamp);
  const long allocations = g_allocations.load() - before;
  for (const ReadStatus status : statuses) EXPECT_EQ(status, ReadStatus::kFrame);
  EXPECT_EQ(gray.data, data);
  return allocations;
}

TEST(AllocationTest, TheCounterSeesAllocations) {
  long before = g_allocations.load();
  auto* boxed = new int(3);
  delete boxed;
  EXPECT_GE(g_allocations.load() - before, 1);
  if (kCountsMalloc) {
    before = g_allocations.load();
    const cv::Mat image(100, 100, CV_8UC1);  // malloc inside libopencv_core
    EXPECT_GE(g_allocations.load() - before, 1);
  }
}

class V4l2AllocationTest : public ::testing::TestWithParam<std::uint32_t> {};

TEST_P(V4l2AllocationTest, NoAllocationPerFrame) {
  FakeV4l2Options fake;
  fake.generator = MakePatternFrameGenerator(320, 240);
  fake.paced = false;
  fake.row_padding = 8;
  fake.formats = {{GetParam(), {{320, 240}}}};
  V4l2Options options;
  options.device = "/dev/fake-video";
  options.width = 320;
  options.height = 240;
  const auto source = OpenV4l2(options, std::make_unique<FakeV4l2Device>(fake));
  EXPECT_EQ(AllocationsOver(source.get(), 100), 0);
}

INSTANTIATE_TEST_SUITE_P(Formats, V4l2AllocationTest,
                         ::testing::Values(V4L2_PIX_FMT_GREY, V4L2_PIX_FMT_YUYV),
                         [](const ::testing::TestParamInfo<std::uint32_t>& param_info) {
                           return std::string(param_info.param == V4L2_PIX_FMT_GREY ? "Grey"
                                                                                    : "Yuyv");
                         });

TEST(ReplayAllocationTest, PreloadedReplayAllocatesNothing) {
  testing::ScratchDir dir;
  for (int i = 0; i < 4; ++i) {
    cv::imwrite((dir / (std::to_string(i) + ".png")).string(), testing::NumberedFrame(i));
  }
  ReplayOptions options;
  options.path = dir.path();
  options.pacing = ReplayPacing::kAsFastAsPossible;
  options.loop = true;  // 100 frames cross 25 loop boundaries
  options.preload = true;
  const auto source = OpenReplay(options);
  EXPECT_EQ(AllocationsOver(source.get(), 100), 0);
  options.pacing = ReplayPacing::kFixedRate;  // sleeping does not allocate either
  options.fps = 1000;
  const auto paced = OpenReplay(options);
  EXPECT_EQ(AllocationsOver(paced.get(), 100), 0);
}

// Decoding per frame: PNG allocates nothing (libpng works in the decoder's reused block);
// libjpeg, under turbojpeg, allocates its per-image pools on every frame, with no hook to
// reuse them. Those counts are pinned, so that any further allocation fails.
TEST(ReplayAllocationTest, OnlyLibjpegAllocatesWhenDecodingPerFrame) {
  testing::ScratchDir dir;
  for (const char* extension : {".png", ".jpg"}) {
    for (int i = 0; i < 4; ++i) {
      cv::imwrite((dir / (std::to_string(i) + extension)).string(), testing::NumberedFrame(i));
    }
    ReplayOptions options;
    options.path = dir.path();
    options.pacing = ReplayPacing::kAsFastAsPossible;
    options.loop = true;
    const auto source = OpenReplay(options);
    const long allocations = AllocationsOver(source.get(), 100);
    std::printf("[ info ] %s replay without preload: %.1f allocations per frame\n", extension,
                static_cast<double>(allocations) / 100.0);
    if (!kCountsMalloc) continue;  // libpng and libjpeg allocate with malloc
    if (std::string(extension) == ".png") {
      EXPECT_EQ(allocations, 0);
    } else {
      EXPECT_LE(allocations, 5 * 100);  // measured: 5.0 per frame, all inside libjpeg
    }
    std::filesystem::remove_all(dir.path());
    std::filesystem::create_directories(dir.path());
  }
  FakeV4l2Options fake;
  fake.generator = MakePatternFrameGenerator(320, 240);
  fake.paced = false;
  fake.formats = {{V4L2_PIX_FMT_MJPEG, {{320, 240}}}};
  V4l2Options options;
  options.device = "/dev/fake-video";
  options.width = 320;
  options.height = 240;
  const auto source = OpenV4l2(options, std::make_unique<FakeV4l2Device>(fake));
  const long allocations = AllocationsOver(source.get(), 100);
  std::printf("[ info ] MJPEG capture (fake encode + decode): %.1f allocations per frame\n",
              static_cast<double>(allocations) / 100.0);
  // measured: 16.0 per frame, in libjpeg's compression (the fake camera) and decompression
  if (kCountsMalloc) {
    EXPECT_LE(allocations, 16 * 100);
  }
}

}  // namespace
}  // namespace sextant
