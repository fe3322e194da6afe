// A map reloaded while sextantd tracks (SIGHUP): offered to every camera's locate stage, each
// of which swaps it in before its next frame, or refused for all of them with the old map kept
// when it cannot serve the running pipelines (another extractor or settings, another training
// camera). Runs on the main loop's thread.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "map_loader.h"
#include "sextant/features/features.h"
#include "sextant/pipeline/stages.h"

namespace sextant::daemon {

class MapSwapper {
 public:
  // The first map, with which the pipelines were made (one locate stage per camera, in the
  // result's order), and what their extract stages run: both stay. A later map must be
  // comparable with `extracting` (DescriptorsComparable: it may differ in the first octave
  // only) and have the first map's cameras.
  MapSwapper(const MapLoader::Result& first, ExtractorInfo extracting,
             std::vector<LocateStage*> locates);

  // A later load: offered to the locate stage, or refused. Returns what happened, for the
  // status's message.
  std::string Offer(MapLoader::Result result);
  // Frees the localizers a swap replaced (here, not on the locate threads). When the pending map
  // came into use in every camera: returns it (to publish its keypoints) and sets *message.
  std::shared_ptr<const KeypointMap> Follow(std::string* message);

  const std::string& map_id() const { return map_id_; }
  const std::string& pending_id() const { return pending_id_; }

 private:
  const std::vector<LocateStage*> locates_;
  const ExtractorInfo extracting_;  // the extract stages'; a reloaded map must compare with it
  const std::vector<Camera> cameras_;
  std::string map_id_;      // the map in use
  std::string pending_id_;  // a loaded map offered to the locate stage, not yet in use
  std::shared_ptr<const KeypointMap> pending_map_;
  std::uint64_t pending_generation_ = 0;
};

}  // namespace sextant::daemon
