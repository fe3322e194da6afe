// Replay of recorded frames as a FrameSource: a folder of images, a TUM-style list (rgb.txt) or
// a video file, paced like the recording, at a fixed rate or as fast as possible.
#pragma once

#include <cstdint>
#include <filesystem>
#include <istream>
#include <memory>
#include <string>
#include <vector>

#include "sextant/capture/frame_source.h"

namespace sextant {

enum class ReplayPacing : std::uint8_t {
  kRecorded,          // the list's timestamps, the video's fps, `fps` for folders
  kFixedRate,         // `fps`
  kAsFastAsPossible,  // no waiting
};

struct ReplayOptions {
  // A folder of images (sorted by name; IsImageFile: png jpg jpeg pgm ppm bmp tif tiff webp), a
  // single image, a TUM-style list ending in .txt ("timestamp filename" lines, '#' comments,
  // names relative to the list's folder), or any other file as a video. PNG and JPEG decode in
  // the process; videos and the other formats need the OpenCV codecs plugin (opencv_codecs.h).
  std::filesystem::path path;
  ReplayPacing pacing = ReplayPacing::kRecorded;
  double fps = 30;  // for kFixedRate, for folders under kRecorded, and for videos without fps
  bool loop = false;
  bool preload = false;  // decode every frame at open so Read() never allocates
  // Paced replays only. A reader more than one frame period behind passes over the frames it
  // is late for (skipped_late, without decoding them) and gets the one due now, as a camera's
  // driver drops the frames nobody dequeued: latency stays bounded on a starved machine.
  // false: every frame is delivered, stamped at its due time, however late.
  bool drop_late = false;
  // Expected frame size; 0 = the first decodable frame's size. Frames of another size are
  // skipped (skipped_size).
  int width = 0, height = 0;

  void Check() const;  // throws InputError naming the bad field (replay.<field>)
};

// Throws InputError (naming the path, and the line for lists) when the path is missing, the
// folder has no images, a list line is malformed, no frame can be decoded, or the video cannot
// be opened; never after that.
std::unique_ptr<FrameSource> OpenReplay(const ReplayOptions& options);

// One line of a TUM-style list: "timestamp filename", the name resolved against `folder`.
struct ReplayListEntry {
  std::string path;
  double time_s = 0;
};
// Reads a list (OpenReplay's .txt case). Throws InputError "NAME:LINE: ..." for a malformed
// line or a timestamp before the previous one, and when the list has no frames.
std::vector<ReplayListEntry> ReadReplayList(std::istream& in, const std::string& name,
                                            const std::filesystem::path& folder);

// The pacing's name, the one word for it in the configuration, on the command line and in
// messages: "recorded", "fixed" or "max".
const char* ReplayPacingName(ReplayPacing pacing);
// ReplayPacing from its name; false for anything else.
bool ParseReplayPacing(const std::string& text, ReplayPacing* pacing);

}  // namespace sextant
