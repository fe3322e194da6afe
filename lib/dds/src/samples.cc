#include "sextant/dds/samples.h"

namespace sextant::dds {

std::string_view TrackingStateName(TrackingState state) {
  switch (state) {
    case TrackingState::kTracking:
      return "ok";  // the verdict's own word (PoseVerdictName): one vocabulary
    case TrackingState::kWeak:
      return "weak";
    case TrackingState::kLost:
      return "lost";
  }
  return "unknown";
}

}  // namespace sextant::dds
