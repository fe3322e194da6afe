// What the fake camera films: a function from frame index to grey image.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <opencv2/core/mat.hpp>

namespace sextant {

// The grey image of frame `index` (counted since the device was created; any size, resized to
// the negotiated one). Returning a shared Mat (a preloaded frame) keeps the fake allocation-free.
using FrameGenerator = std::function<cv::Mat(std::uint64_t index)>;

// Cycles the frames of a replay source (replay.h: folder, rgb.txt or video), decoded once here,
// so poses computed on fake-camera frames are real. Throws InputError like OpenReplay.
FrameGenerator MakeReplayFrameGenerator(const std::filesystem::path& path);
// A deterministic texture that shifts with the index (16 precomputed frames, then repeats).
FrameGenerator MakePatternFrameGenerator(int width, int height);

}  // namespace sextant
