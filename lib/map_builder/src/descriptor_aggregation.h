// One 3D keypoint's descriptor from its views' 2D descriptors: a consistent candidate per view,
// then eq. (2) or another aggregation (AggregateDescriptors, in builder.h).
#pragma once

#include <cstdint>
#include <vector>

#include "view_matching.h"

namespace sextant {

// Picks one candidate per view so that the chosen descriptors agree: views with a single
// candidate fix the reference (their mean); every other view takes its candidate nearest to it.
// Without this, averaging would mix descriptors computed at different orientations.
void ChooseConsistentCandidates(const std::vector<const Correspondence*>& views,
                                std::vector<std::uint8_t>* rows,
                                std::vector<KeypointObservation>* observations);

}  // namespace sextant
