// The vectorised inner loops of sextant-sift (sift_kernels.cc, Highway with dynamic dispatch:
// the widest instruction set the CPU has). Planes are float images, row-major, `stride` floats
// between rows, readable a few floats before the first and after the last row.
#pragma once

#include <cstddef>
#include <cstdint>

namespace sextant::sift {

struct Plane {
  float* data = nullptr;
  int width = 0, height = 0;
  std::ptrdiff_t stride = 0;
  float* Row(int y) const { return data + y * stride; }
};

// Scratch of a blur: a ring of 2 * radius + 1 rows, one padded row and its row pointers.
struct BlurScratch {
  float* ring = nullptr;           // (2 * max_radius + 1) * stride floats
  float* padded_row = nullptr;     // stride + 2 * max_radius floats
  const float** rows = nullptr;    // 2 * max_radius + 1 pointers
  std::ptrdiff_t ring_stride = 0;  // floats between ring rows (>= every plane's stride)
};

// dst = src blurred by the symmetric kernel k[0..radius] (k[0] the centre), reflect-101 borders
// like OpenCV's BORDER_DEFAULT. When dog is not null it also receives dst - src (the
// difference of Gaussians, fused to save a pass). Columns past the width get junk. Only rows
// [y_begin, y_end) of dst (and dog) are written, each exactly as a whole-plane blur writes it,
// so that threads with scratches of their own can share one plane.
void GaussianBlur(const Plane& src, const float* kernel, int radius, const BlurScratch& scratch,
                  const Plane& dst, const Plane* dog, int y_begin, int y_end);

// The x in [x_begin, x_end) of row y of `layer` (a DoG plane; below/above its neighbours in
// scale) with |D| > threshold that are maxima (D > 0, >= all 26 neighbours) or minima (D < 0,
// <= all 26), as OpenCV compares them. Needs 1 <= y < height - 1 and 1 <= x_begin. Writes them
// to `out` (room for x_end - x_begin + 64 entries) and returns how many.
int FindExtremaInRow(const Plane& below, const Plane& layer, const Plane& above, int y, int x_begin,
                     int x_end, float threshold, std::int32_t* out);

// Scratch for the per-keypoint loops: room for 2 * window radius + 1 + 64 weights each.
struct KeypointScratch {
  float* weights_x = nullptr;
  float* weights_y = nullptr;
};

// Both histograms take the gradients of a Gaussian layer where they need them: orientation
// atan2(I(y-1) - I(y+1), I(x+1) - I(x-1)) (OpenCV's SIFT convention, y up), pixels on the
// one-pixel border skipped as OpenCV's SIFT skips them.

// Unsmoothed orientation histogram of `bins` bins around (x, y) (octave pixels): gradients of
// the pixels within `radius` (rounded centre), weighted by a Gaussian of `sigma` about (x, y).
void OrientationHistogram(const Plane& gauss, float x, float y, int radius, float sigma, int bins,
                          const KeypointScratch& scratch, float* hist);

// The 4x4x8 SIFT histogram (128 floats, unnormalised, OpenCV's bin order) about (x, y) with
// OpenCV's descriptor angle `angle_turns` (360 - keypoint angle, in turns), spatial bins of
// `hist_width` pixels, trilinear interpolation and a Gaussian window of sigma d/2 bins, over the
// pixels within `radius` of the rounded centre.
void DescriptorHistogram(const Plane& gauss, float x, float y, float angle_turns, float hist_width,
                         int radius, const KeypointScratch& scratch, float* descriptor);

// The instruction set the dispatch picked, e.g. "AVX3" (for the benchmark's record).
const char* TargetName();

}  // namespace sextant::sift
