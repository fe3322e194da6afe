#include "sextant/capture/frame_source.h"

namespace sextant {

const char* ReadStatusName(ReadStatus status) {
  switch (status) {
    case ReadStatus::kFrame:
      return "frame";
    case ReadStatus::kSkipped:
      return "skipped";
    case ReadStatus::kNoFrame:
      return "no frame";
    case ReadStatus::kDeviceLost:
      return "device lost";
    case ReadStatus::kEndOfStream:
      return "end of stream";
  }
  return "?";
}

const char* SourceStateName(SourceState state) {
  switch (state) {
    case SourceState::kStreaming:
      return "streaming";
    case SourceState::kReopening:
      return "reopening";
    case SourceState::kEnded:
      return "ended";
  }
  return "?";
}

}  // namespace sextant
