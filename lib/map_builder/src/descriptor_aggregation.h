// One 3D keypoint's descriptor from its views' 2D descriptors: a consistent candidate per view,
// then eq. (2) or another aggregation.
#pragma once

#include <cstdint>
#include <vector>

#include "sextant/map_builder/builder.h"
#include "view_matching.h"

namespace sextant {

// Picks one candidate per view so that the chosen descriptors agree: views with a single
// candidate fix the reference (their mean); every other view takes its candidate nearest to it.
// Without this, averaging would mix descriptors computed at different orientations.
void ChooseConsistentCandidates(const std::vector<const Correspondence*>& views,
                                std::vector<std::uint8_t>* rows,
                                std::vector<KeypointObservation>* observations);

// Eq. (2) and the other aggregations, over one point's 2D descriptors (rows of 128 bytes).
// With kAll the rows are returned unchanged.
std::vector<std::uint8_t> AggregateDescriptors(const std::vector<std::uint8_t>& rows,
                                               DescriptorAggregation aggregation);

}  // namespace sextant
