#include "sextant/fake_camera/device_string.h"

#include <fmt/format.h>
#include <linux/videodev2.h>

#include <cstdint>
#include <limits>
#include <vector>

#include "sextant/core/error.h"
#include "sextant/fake_camera/frame_generators.h"
#include "sextant/internal/text_parse.h"

namespace sextant {
namespace {

std::vector<std::string_view> Split(std::string_view text, char separator) {
  std::vector<std::string_view> parts;
  std::size_t start = 0;
  for (;;) {
    const std::size_t end = text.find(separator, start);
    parts.push_back(text.substr(start, end == std::string_view::npos ? end : end - start));
    if (end == std::string_view::npos) return parts;
    start = end + 1;
  }
}

}  // namespace

FakeV4l2Options ParseFakeV4l2DeviceString(const std::string& device) {
  constexpr const char* kKeys =
      "formats, sizes, max_fps, paced, padding, quality, buffers, unplug_at, unplug_ms, "
      "unplug_every, corrupt";
  if (!IsFakeV4l2DeviceString(device)) {
    throw InputError("device '" + device + "' is not a fake device (fake:...)");
  }
  const std::string_view rest = std::string_view(device).substr(kFakeV4l2DevicePrefix.size());
  const std::size_t question = rest.find('?');
  const std::string path(rest.substr(0, question));
  const auto fail = [&](std::string_view key, const std::string& what) -> void {
    throw InputError(fmt::format("device '{}': key '{}': {}", device, key, what));
  };
  const auto integer = [&](std::string_view key, std::string_view value, long min, long max) {
    long number = 0;
    if (!internal::ParseNumber(value, &number) || number < min || number > max) {
      fail(key, fmt::format("expected an integer in [{}, {}], got '{}'", min, max, value));
    }
    return number;
  };

  FakeV4l2Options options;
  std::vector<std::uint32_t> fourccs = {V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_MJPEG};
  std::vector<cv::Size> sizes;
  if (question != std::string_view::npos) {
    for (const std::string_view pair : Split(rest.substr(question + 1), '&')) {
      if (pair.empty()) continue;
      const std::size_t equals = pair.find('=');
      const std::string_view key = pair.substr(0, equals);
      if (equals == std::string_view::npos) fail(key, "has no value (expected key=value)");
      const std::string_view value = pair.substr(equals + 1);
      if (key == "formats") {
        fourccs.clear();
        for (const std::string_view name : Split(value, ',')) {
          if (name == "GREY") {
            fourccs.push_back(V4L2_PIX_FMT_GREY);
          } else if (name == "YUYV") {
            fourccs.push_back(V4L2_PIX_FMT_YUYV);
          } else if (name == "MJPEG" || name == "MJPG") {
            fourccs.push_back(V4L2_PIX_FMT_MJPEG);
          } else if (name == "RGB3") {
            fourccs.push_back(V4L2_PIX_FMT_RGB24);
          } else {
            fail(key, fmt::format("unknown format '{}' (known: GREY, YUYV, MJPEG, RGB3)", name));
          }
        }
      } else if (key == "sizes") {
        for (const std::string_view text : Split(value, ',')) {
          const std::size_t x = text.find('x');
          int w = 0, h = 0;
          if (x == std::string_view::npos || !internal::ParseNumber(text.substr(0, x), &w) ||
              !internal::ParseNumber(text.substr(x + 1), &h)) {
            fail(key, fmt::format("expected WxH[,WxH...], got '{}'", text));
          }
          sizes.emplace_back(w, h);
        }
      } else if (key == "max_fps") {
        if (!internal::ParseNumber(value, &options.max_fps)) {
          fail(key, fmt::format("expected a number, got '{}'", value));
        }
      } else if (key == "paced") {
        options.paced = integer(key, value, 0, 1) == 1;
      } else if (key == "padding") {
        options.row_padding = static_cast<int>(integer(key, value, 0, 4096));
      } else if (key == "quality") {
        options.jpeg_quality = static_cast<int>(integer(key, value, 1, 100));
      } else if (key == "buffers") {
        options.max_buffers = static_cast<int>(integer(key, value, 2, 32));
      } else if (key == "unplug_at") {
        options.unplug_at_frame = integer(key, value, 0, std::numeric_limits<long>::max());
      } else if (key == "unplug_ms") {
        options.unplug_ms = static_cast<int>(integer(key, value, 0, 3'600'000));
      } else if (key == "unplug_every") {
        options.unplug_every = integer(key, value, 1, std::numeric_limits<long>::max());
      } else if (key == "corrupt") {
        for (const std::string_view frame : Split(value, ',')) {
          options.corrupt_frames.push_back(
              static_cast<std::uint64_t>(integer(key, frame, 0, std::numeric_limits<long>::max())));
        }
      } else {
        fail(key, fmt::format("unknown key (known: {})", kKeys));
      }
    }
  }
  if (fourccs.empty()) fail("formats", "no format given");
  options.generator = path.empty()
                          ? MakePatternFrameGenerator(sizes.empty() ? 640 : sizes[0].width,
                                                      sizes.empty() ? 480 : sizes[0].height)
                          : MakeReplayFrameGenerator(path);
  if (sizes.empty()) sizes.push_back(options.generator(0).size());
  for (const std::uint32_t fourcc : fourccs) options.formats.push_back({fourcc, sizes});
  try {
    options.Check();
  } catch (const InputError& error) {
    throw InputError(fmt::format("device '{}': {}", device, error.what()));
  }
  return options;
}

std::unique_ptr<V4l2Device> CreateV4l2DeviceFor(const std::string& device) {
  if (!IsFakeV4l2DeviceString(device)) return CreateSystemV4l2Device();
  return std::make_unique<FakeV4l2Device>(ParseFakeV4l2DeviceString(device));
}

}  // namespace sextant
