#include "map_swapper.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "sextant/features/extractor.h"

namespace sextant::daemon {
MapSwapper::MapSwapper(const MapLoader::Result& first, ExtractorInfo extracting,
                       std::vector<LocateStage*> locates)
    : locates_(std::move(locates)),
      extracting_(std::move(extracting)),
      cameras_(first.cameras),
      map_id_(first.loaded.id) {}

std::string MapSwapper::Offer(MapLoader::Result result) {
  std::string refusal = result.error;
  if (refusal.empty() && !DescriptorsComparable(result.loaded.map->extractor, extracting_)) {
    // The extract stages keep their extractor: descriptors of another one do not compare. A
    // map rebuilt on the doubled image (or back) does.
    refusal = fmt::format("the map was built with {} but sextantd extracts {}; restart it",
                          result.loaded.map->extractor.ToString(), extracting_.ToString());
  }
  if (refusal.empty() && !(result.cameras == cameras_)) {
    refusal = "the map's training camera differs from the one in use; restart sextantd";
  }
  if (!refusal.empty()) {
    std::string message = "map reload refused, the old map is kept: " + refusal;
    spdlog::error("{}", message);
    return message;
  }
  bool replaced = false;
  for (std::size_t i = 0; i < locates_.size(); ++i) {
    auto swap = std::make_unique<LocateStage::LocalizerSwap>();
    swap->localizer = std::move(result.localizers[i]);
    swap->generation = result.generation;
    // A pending map that no frame took yet is replaced, and freed here, on the main thread.
    replaced = locates_[i]->OfferLocalizer(std::move(swap)) != nullptr || replaced;
  }
  if (replaced) {
    spdlog::info("map {} replaced by a newer load before every camera used it", pending_id_);
  }
  pending_id_ = result.loaded.id;
  pending_map_ = result.loaded.map;
  pending_generation_ = result.generation;
  spdlog::info("map {} loaded in {:.2f} s: {} keypoints; swapped in before the next frame",
               pending_id_, result.seconds, pending_map_->size());
  return fmt::format("map loaded ({} keypoints, {:.2f} s), waiting for a frame",
                     pending_map_->size(), result.seconds);
}

std::shared_ptr<const KeypointMap> MapSwapper::Follow(std::string* message) {
  bool in_use = pending_generation_ != 0;
  for (LocateStage* locate : locates_) {
    locate->TakeRetired();
    in_use = in_use && locate->active_generation() == pending_generation_;
  }
  if (!in_use) return nullptr;
  map_id_ = pending_id_;
  pending_id_.clear();
  pending_generation_ = 0;
  *message = fmt::format("map reloaded ({} keypoints)", pending_map_->size());
  spdlog::info("{}, id {}", *message, map_id_);
  return std::move(pending_map_);
}

}  // namespace sextant::daemon
