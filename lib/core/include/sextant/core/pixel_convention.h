// The one place where pixel conventions meet.
//
// Sextant uses the OpenCV convention everywhere: pixel (0,0) is the centre of the top-left pixel,
// so the image spans [-0.5, w-0.5] x [-0.5, h-0.5]. COLMAP puts (0,0) at the corner of the
// top-left pixel (its image spans [0, w] x [0, h]). Readers and writers of COLMAP files convert
// here and nowhere else.
#pragma once

namespace sextant {

inline constexpr double kColmapPixelOffset = 0.5;

// A COLMAP coordinate (corner origin) in Sextant's convention (centre origin).
constexpr double PixelFromColmap(double colmap_coordinate) {
  return colmap_coordinate - kColmapPixelOffset;
}
// A Sextant coordinate in COLMAP's convention.
constexpr double ColmapFromPixel(double coordinate) { return coordinate + kColmapPixelOffset; }

// True when a point in Sextant's convention lies on the image of width x height pixels.
constexpr bool InsideImage(double u, double v, int width, int height) {
  return u >= -0.5 && v >= -0.5 && u < width - 0.5 && v < height - 0.5;
}

}  // namespace sextant
