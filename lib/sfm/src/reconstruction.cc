#include "sextant/sfm/reconstruction.h"

namespace sextant {

std::string_view NormalSourceName(NormalSource source) {
  switch (source) {
    case NormalSource::kNone:
      return "none";
    case NormalSource::kInput:
      return "input";
    case NormalSource::kPca:
      return "pca";
    case NormalSource::kViewDirection:
      return "view-direction";
  }
  return "unknown";
}

const Image* Reconstruction::FindImageByName(std::string_view name) const {
  // Linear: called once per query image, next to work that dwarfs a scan of the image list.
  for (const auto& [id, image] : images) {
    if (image.name == name) return &image;
  }
  return nullptr;
}

}  // namespace sextant
