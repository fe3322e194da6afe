// A map reloaded while sextantd tracks (SIGHUP): offered to the locate stage, which swaps it in
// before its next frame, or refused with the old map kept when it cannot serve the running
// pipeline (another extractor, another training camera). Runs on the main loop's thread.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "map_loader.h"
#include "sextant/pipeline/stages.h"

namespace sextant::daemon {

class MapSwapper {
 public:
  // The first map, with which the pipeline was made: its extractor and camera stay.
  MapSwapper(const MapLoader::Result& first, LocateStage* locate);

  // A later load: offered to the locate stage, or refused. Returns what happened, for the
  // status's message.
  std::string Offer(MapLoader::Result result);
  // Frees the localizer a swap replaced (here, not on the locate thread). When the pending map
  // came into use: returns it (to publish its keypoints) and sets *message.
  std::shared_ptr<const KeypointMap> Follow(std::string* message);

  const std::string& map_id() const { return map_id_; }
  const std::string& pending_id() const { return pending_id_; }

 private:
  LocateStage* locate_;
  const ExtractorInfo
      extractor_;  // the extract stage's; a reloaded map must have been built with it
  const Camera camera_;
  std::string map_id_;      // the map in use
  std::string pending_id_;  // a loaded map offered to the locate stage, not yet in use
  std::shared_ptr<const KeypointMap> pending_map_;
  std::uint64_t pending_generation_ = 0;
};

}  // namespace sextant::daemon
