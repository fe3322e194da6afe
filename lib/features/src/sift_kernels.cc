// Highway kernels of sextant-sift, compiled once per instruction set (foreach_target) and
// dispatched at run time to the widest one the CPU has. Every loop works on whole vectors:
// planes are padded to a multiple of 64 floats per row, so the tail of a row is computed on
// junk columns instead of being special-cased.

#include "sift_kernels.h"

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "src/sift_kernels.cc"
#include <hwy/foreach_target.h>  // must precede highway.h
#include <hwy/highway.h>
// After highway.h: per-target like it.
#include <hwy/contrib/math/math-inl.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>

HWY_BEFORE_NAMESPACE();
namespace sextant::sift {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

using DF = hn::ScalableTag<float>;
using DI = hn::RebindToSigned<DF>;
using VF = hn::Vec<DF>;

// Room for one vector of any target, in lanes.
constexpr std::size_t kMaxLanes = HWY_MAX_BYTES / sizeof(float);

int Reflect101(int i, int n) {
  if (n == 1) return 0;
  while (i < 0 || i >= n) i = i < 0 ? -i : 2 * (n - 1) - i;
  return i;
}

// out[x] = sum_j k[|j|] in(x + j) for x in [0, n), n a multiple of the lane count, where in is
// the source row when the whole vector's taps lie inside it and the padded row (source row at
// offset radius, reflected borders) otherwise.
void BlurRow(const float* src, const float* padded, int width, float* out, std::ptrdiff_t n,
             const float* k, int radius) {
  const DF d;
  const std::ptrdiff_t lanes = static_cast<std::ptrdiff_t>(hn::Lanes(d));
  const VF k0 = hn::Set(d, k[0]);
  for (std::ptrdiff_t x = 0; x < n; x += lanes) {
    const bool inside = x >= radius && x + lanes + radius <= width;
    const float* p = inside ? src + x : padded + radius + x;
    VF acc = hn::Mul(k0, hn::LoadU(d, p));
    for (int j = 1; j <= radius; ++j) {
      acc = hn::MulAdd(hn::Set(d, k[j]), hn::Add(hn::LoadU(d, p - j), hn::LoadU(d, p + j)), acc);
    }
    hn::StoreU(acc, d, out + x);
  }
}

void GaussianBlurImpl(const Plane& src, const float* kernel, int radius, const BlurScratch& scratch,
                      const Plane& dst, const Plane* dog, int y_begin, int y_end) {
  const DF d;
  const int lanes = static_cast<int>(hn::Lanes(d));
  const int width = src.width, height = src.height;
  const std::ptrdiff_t n = (width + lanes - 1) / lanes * lanes;
  const int ring_rows = 2 * radius + 1;
  float* padded = scratch.padded_row;
  // Horizontal pass of source row q into its ring slot; the ring holds the last 2r+1 rows,
  // which (with one reflection at each border) are all the vertical pass needs. The padded
  // row only needs the ends that the border vectors read.
  auto horizontal = [&](int q) {
    const float* s = src.Row(q);
    auto fill = [&](int from, int to) {
      for (int i = std::max(from, -radius); i < std::min(to, width + radius); ++i) {
        padded[radius + i] = s[Reflect101(i, width)];
      }
    };
    fill(-radius, 2 * radius + 2 * lanes);
    fill(width - 2 * radius - 2 * lanes, width + radius);
    BlurRow(s, padded, width, scratch.ring + (q % ring_rows) * scratch.ring_stride, n, kernel,
            radius);
  };
  // Rows above y_begin - radius are never read (reflections at the top read rows below).
  int next_row = std::max(0, y_begin - radius);
  const VF k0 = hn::Set(d, kernel[0]);
  for (int y = y_begin; y < y_end; ++y) {
    const int last_needed = std::min(height - 1, y + radius);
    while (next_row <= last_needed) horizontal(next_row++);
    for (int j = -radius; j <= radius; ++j) {
      scratch.rows[j + radius] =
          scratch.ring + (Reflect101(y + j, height) % ring_rows) * scratch.ring_stride;
    }
    const float* const* rows = scratch.rows + radius;
    float* out = dst.Row(y);
    const float* in = src.Row(y);
    float* dog_row = dog != nullptr ? dog->Row(y) : nullptr;
    for (std::ptrdiff_t x = 0; x < n; x += lanes) {
      VF acc = hn::Mul(k0, hn::LoadU(d, rows[0] + x));
      for (int j = 1; j <= radius; ++j) {
        acc = hn::MulAdd(hn::Set(d, kernel[j]),
                         hn::Add(hn::LoadU(d, rows[-j] + x), hn::LoadU(d, rows[j] + x)), acc);
      }
      hn::StoreU(acc, d, out + x);
      if (dog_row != nullptr) hn::StoreU(hn::Sub(acc, hn::LoadU(d, in + x)), d, dog_row + x);
    }
  }
}

int FindExtremaInRowImpl(const Plane& below, const Plane& layer, const Plane& above, int y,
                         int x_begin, int x_end, float threshold, std::int32_t* out) {
  const DF d;
  const DI di;
  const int lanes = static_cast<int>(hn::Lanes(d));
  const std::ptrdiff_t s = layer.stride;
  const float* c = layer.Row(y);
  const float* b = below.Row(y);
  const float* a = above.Row(y);
  const VF positive = hn::Set(d, threshold), negative = hn::Set(d, -threshold);
  const auto iota = hn::Iota(di, 0);
  int count = 0;
  for (int x = x_begin; x < x_end; x += lanes) {
    const VF v = hn::LoadU(d, c + x);
    const auto valid = hn::FirstN(d, static_cast<std::size_t>(x_end - x));
    auto is_max = hn::And(hn::Gt(v, positive), valid);
    auto is_min = hn::And(hn::Lt(v, negative), valid);
    if (hn::AllFalse(d, hn::Or(is_max, is_min))) continue;
    // The 8 neighbours in the same layer reject most candidates before the 18 in the others.
    VF hi = hn::Max(hn::LoadU(d, c + x - 1), hn::LoadU(d, c + x + 1));
    VF lo = hn::Min(hn::LoadU(d, c + x - 1), hn::LoadU(d, c + x + 1));
    for (const float* row : {c - s, c + s}) {
      for (int dx = -1; dx <= 1; ++dx) {
        const VF n = hn::LoadU(d, row + x + dx);
        hi = hn::Max(hi, n);
        lo = hn::Min(lo, n);
      }
    }
    is_max = hn::And(is_max, hn::Ge(v, hi));
    is_min = hn::And(is_min, hn::Le(v, lo));
    if (hn::AllFalse(d, hn::Or(is_max, is_min))) continue;
    for (const float* plane : {b, a}) {
      for (const float* row : {plane - s, plane, plane + s}) {
        for (int dx = -1; dx <= 1; ++dx) {
          const VF n = hn::LoadU(d, row + x + dx);
          hi = hn::Max(hi, n);
          lo = hn::Min(lo, n);
        }
      }
    }
    const auto found = hn::Or(hn::And(is_max, hn::Ge(v, hi)), hn::And(is_min, hn::Le(v, lo)));
    if (hn::AllFalse(d, found)) continue;
    count += static_cast<int>(hn::CompressStore(hn::Add(iota, hn::Set(di, x)),
                                                hn::RebindMask(di, found), di, out + count));
  }
  return count;
}

// atan2(y, x) in turns [0, 1), OpenCV's fastAtan2 polynomial (error below 0.01 degrees).
VF Atan2Turns(DF d, VF y, VF x) {
  constexpr float kToTurns = static_cast<float>(1.0 / (2 * M_PI));
  const VF ax = hn::Abs(x), ay = hn::Abs(y);
  const VF ratio = hn::Div(hn::Min(ax, ay), hn::Add(hn::Max(ax, ay), hn::Set(d, 1e-30f)));
  const VF r2 = hn::Mul(ratio, ratio);
  VF t = hn::MulAdd(hn::Set(d, -0.04432655554792128f * kToTurns), r2,
                    hn::Set(d, 0.1555786518463281f * kToTurns));
  t = hn::MulAdd(t, r2, hn::Set(d, -0.3258083974640975f * kToTurns));
  t = hn::MulAdd(t, r2, hn::Set(d, 0.9997878412794807f * kToTurns));
  t = hn::Mul(t, ratio);
  t = hn::IfThenElse(hn::Lt(ax, ay), hn::Sub(hn::Set(d, 0.25f), t), t);
  t = hn::IfThenElse(hn::Lt(x, hn::Zero(d)), hn::Sub(hn::Set(d, 0.5f), t), t);
  t = hn::IfThenElse(hn::Lt(y, hn::Zero(d)), hn::Sub(hn::Set(d, 1.0f), t), t);
  return hn::IfThenElse(hn::Ge(t, hn::Set(d, 1.0f)), hn::Sub(t, hn::Set(d, 1.0f)), t);
}

// Gradient of a Gaussian layer at the lanes of p (a pointer into a row, stride s): magnitude,
// and orientation in turns of atan2(I(y-1) - I(y+1), I(x+1) - I(x-1)). Computed where needed
// rather than stored: two gradient planes per layer cost more memory traffic than the math.
HWY_INLINE void GradientAt(DF d, const float* p, std::ptrdiff_t s, VF* magnitude, VF* turns) {
  const VF dx = hn::Sub(hn::LoadU(d, p + 1), hn::LoadU(d, p - 1));
  const VF dy = hn::Sub(hn::LoadU(d, p - s), hn::LoadU(d, p + s));
  *magnitude = hn::Sqrt(hn::MulAdd(dx, dx, hn::Mul(dy, dy)));
  *turns = Atan2Turns(d, dy, dx);
}

// The pixels within `radius` of the rounded centre that have a gradient (not on the border).
struct Window {
  int x0, x1, y0, y1;  // inclusive
  bool Empty() const { return x0 > x1 || y0 > y1; }
};
Window WindowAround(const Plane& p, float x, float y, int radius) {
  const int ix = static_cast<int>(std::lrint(x)), iy = static_cast<int>(std::lrint(y));
  return {std::max(1, ix - radius), std::min(p.width - 2, ix + radius), std::max(1, iy - radius),
          std::min(p.height - 2, iy + radius)};
}

// weights[i] = exp(scale * (first + i - centre)^2) for i < count, then a vector of zeros.
void GaussianWeights(int first, int count, float centre, float scale, float* weights) {
  const DF d;
  const int lanes = static_cast<int>(hn::Lanes(d));
  const VF iota = hn::Iota(d, 0.0f), scale_v = hn::Set(d, scale);
  for (int i = 0; i < count; i += lanes) {
    const VF t = hn::Add(iota, hn::Set(d, static_cast<float>(first + i) - centre));
    hn::StoreU(hn::Exp(d, hn::Mul(scale_v, hn::Mul(t, t))), d, weights + i);
  }
  std::fill(weights + count, weights + count + kMaxLanes, 0.0f);
}

void OrientationHistogramImpl(const Plane& gauss, float x, float y, int radius, float sigma,
                              int bins, const KeypointScratch& scratch, float* hist) {
  const DF d;
  const DI di;
  const int lanes = static_cast<int>(hn::Lanes(d));
  std::fill(hist, hist + bins, 0.0f);
  const Window w = WindowAround(gauss, x, y, radius);
  if (w.Empty()) return;
  const float scale = -1.0f / (2 * sigma * sigma);
  GaussianWeights(w.x0, w.x1 - w.x0 + 1, x, scale, scratch.weights_x);
  GaussianWeights(w.y0, w.y1 - w.y0 + 1, y, scale, scratch.weights_y);
  const VF bins_v = hn::Set(d, static_cast<float>(bins));
  const auto bins_i = hn::Set(di, bins), last_bin = hn::Set(di, bins - 1);
  HWY_ALIGN float weighted[kMaxLanes];
  HWY_ALIGN std::int32_t bin_of[kMaxLanes];
  for (int yy = w.y0; yy <= w.y1; ++yy) {
    const float* row = gauss.Row(yy);
    const VF wy = hn::Set(d, scratch.weights_y[yy - w.y0]);
    for (int xx = w.x0; xx <= w.x1; xx += lanes) {
      VF mag, turns;
      GradientAt(d, row + xx, gauss.stride, &mag, &turns);
      const VF weight = hn::Mul(hn::LoadU(d, scratch.weights_x + (xx - w.x0)), wy);
      hn::Store(hn::Mul(mag, weight), d, weighted);
      auto bin = hn::NearestInt(hn::Mul(turns, bins_v));
      bin = hn::IfThenElse(hn::Gt(bin, last_bin), hn::Sub(bin, bins_i), bin);
      hn::Store(bin, di, bin_of);
      const int valid = std::min(lanes, w.x1 - xx + 1);
      for (int i = 0; i < valid; ++i) hist[bin_of[i]] += weighted[i];
    }
  }
}

// The dx for which |a dx + b| < limit, as [lo, hi] (empty when lo > hi).
void SlabInterval(float a, float b, float limit, float* lo, float* hi) {
  constexpr float kFar = 1e6f;
  if (std::abs(a) < 1e-12f) {
    *lo = std::abs(b) < limit ? -kFar : kFar;
    *hi = std::abs(b) < limit ? kFar : -kFar;
    return;
  }
  float l = (-limit - b) / a, h = (limit - b) / a;
  if (l > h) std::swap(l, h);
  *lo = std::max(l, -kFar);
  *hi = std::min(h, kFar);
}

void DescriptorHistogramImpl(const Plane& gauss, float x, float y, float angle_turns,
                             float hist_width, int radius, const KeypointScratch& scratch,
                             float* descriptor) {
  constexpr int kD = 4, kN = 8;  // 4x4 spatial bins of 8 orientations
  // Cells of 8 orientation bins on a (d+2)^2 grid: the border cells take the weight that
  // falls outside and are dropped, as in OpenCV's padded histogram.
  constexpr int kGrid = kD + 2, kCellFloats = kGrid * kGrid * kN;
  const DF d;
  const DI di;
  const int lanes = static_cast<int>(hn::Lanes(d));
  // Each sample adds an 8-bin vector (its two orientation bins) to 4 cells. Neighbouring
  // samples mostly hit the same cells; spreading consecutive lanes over kCopies histograms
  // keeps those read-modify-write chains through memory independent.
  constexpr int kCopies = 4;
  HWY_ALIGN float cells[kCopies][kCellFloats] = {};
  const Window w = WindowAround(gauss, x, y, radius);
  if (!w.Empty()) {
    const double angle = 2 * M_PI * angle_turns;
    const float cos_t = static_cast<float>(std::cos(angle)) / hist_width;
    const float sin_t = static_cast<float>(std::sin(angle)) / hist_width;
    // Window: a Gaussian of sigma = d/2 bins, exp(-(c^2 + r^2) / (d^2 / 2)) over rotated bins,
    // which is separable in the unrotated pixel offsets.
    const float scale = -1.0f / (kD * kD * 0.5f * hist_width * hist_width);
    GaussianWeights(w.x0, w.x1 - w.x0 + 1, x, scale, scratch.weights_x);
    GaussianWeights(w.y0, w.y1 - w.y0 + 1, y, scale, scratch.weights_y);
    // A sample counts when its bin coordinates lie in (-1, d): |rotated offset| < d/2 + 1/2.
    constexpr float kHalf = kD / 2.0f + 0.5f;
    const VF offset = hn::Set(d, kD / 2.0f - 0.5f);
    const VF minus_one = hn::Set(d, -1.0f), dv = hn::Set(d, static_cast<float>(kD));
    const VF cos_v = hn::Set(d, cos_t), sin_v = hn::Set(d, sin_t);
    // Iota once: on some targets it goes through memory.
    const VF iota = hn::Iota(d, 0.0f);
    const VF angle_v = hn::Set(d, angle_turns), bins_v = hn::Set(d, static_cast<float>(kN));
    // Per lane: the spatial weights of the 4 corner cells (magnitude and window included), the
    // orientation bin coordinate and the first cell.
    HWY_ALIGN float corner[4][kMaxLanes];
    HWY_ALIGN float orientation[kMaxLanes];
    HWY_ALIGN std::int32_t first_cell[kMaxLanes];
    const hn::CappedTag<float, kN> d8;  // one cell, in one or two vectors
    const int lanes8 = static_cast<int>(hn::Lanes(d8));
    const auto bin_index = hn::Iota(d8, 0.0f);
    for (int yy = w.y0; yy <= w.y1; ++yy) {
      const float dy = static_cast<float>(yy) - y;
      const float c_row = -dy * sin_t, r_row = dy * cos_t;
      // Only the pixels whose rotated offset lies in the square of bins.
      float lo_c, hi_c, lo_r, hi_r;
      SlabInterval(cos_t, c_row, kHalf, &lo_c, &hi_c);
      SlabInterval(sin_t, r_row, kHalf, &lo_r, &hi_r);
      const float lo = std::max(lo_c, lo_r), hi = std::min(hi_c, hi_r);
      if (lo > hi) continue;
      const int xa = std::max(w.x0, static_cast<int>(std::floor(x + lo)));
      const int xb = std::min(w.x1, static_cast<int>(std::ceil(x + hi)));
      const float* row = gauss.Row(yy);
      const VF wy = hn::Set(d, scratch.weights_y[yy - w.y0]);
      const VF c_row_v = hn::Set(d, c_row), r_row_v = hn::Set(d, r_row);
      for (int xx = xa; xx <= xb; xx += lanes) {
        const VF dx = hn::Add(iota, hn::Set(d, static_cast<float>(xx) - x));
        const VF rbin = hn::Add(hn::MulAdd(dx, sin_v, r_row_v), offset);
        const VF cbin = hn::Add(hn::MulAdd(dx, cos_v, c_row_v), offset);
        const auto inside = hn::And(hn::And(hn::And(hn::Gt(rbin, minus_one), hn::Lt(rbin, dv)),
                                            hn::And(hn::Gt(cbin, minus_one), hn::Lt(cbin, dv))),
                                    hn::FirstN(d, static_cast<std::size_t>(xb - xx + 1)));
        const VF weight = hn::Mul(hn::LoadU(d, scratch.weights_x + (xx - w.x0)), wy);
        VF gradient, turns;
        GradientAt(d, row + xx, gauss.stride, &gradient, &turns);
        const VF mag = hn::IfThenElseZero(inside, hn::Mul(gradient, weight));
        // Orientation relative to the keypoint's, in bins [0, 8].
        VF obin = hn::Mul(hn::Sub(turns, angle_v), bins_v);
        obin = hn::IfThenElse(hn::Lt(obin, hn::Zero(d)), hn::Add(obin, bins_v), obin);
        hn::Store(hn::IfThenElseZero(inside, obin), d, orientation);
        // Bilinear split over the 4 cells around the sample (OpenCV's trilinear weights, with
        // the orientation part applied per cell below).
        const VF r0 = hn::Floor(rbin), c0 = hn::Floor(cbin);
        const VF rf = hn::Sub(rbin, r0), cf = hn::Sub(cbin, c0);
        const VF v_r1 = hn::Mul(mag, rf), v_r0 = hn::Sub(mag, v_r1);
        const VF v_rc11 = hn::Mul(v_r1, cf), v_rc01 = hn::Mul(v_r0, cf);
        hn::Store(hn::Sub(v_r0, v_rc01), d, corner[0]);  // (r0, c0)
        hn::Store(v_rc01, d, corner[1]);                 // (r0, c0 + 1)
        hn::Store(hn::Sub(v_r1, v_rc11), d, corner[2]);  // (r0 + 1, c0)
        hn::Store(v_rc11, d, corner[3]);                 // (r0 + 1, c0 + 1)
        // Lanes outside have zero weight; clamp their (junk) bins so the index stays valid.
        const VF zero = hn::Zero(d), one = hn::Set(d, 1.0f);
        const VF r_idx = hn::IfThenElse(inside, hn::Add(r0, one), zero);
        const VF c_idx = hn::IfThenElse(inside, hn::Add(c0, one), zero);
        hn::Store(
            hn::ConvertTo(di, hn::MulAdd(r_idx, hn::Set(d, static_cast<float>(kGrid)), c_idx)), di,
            first_cell);
        const int valid = std::min(lanes, xb - xx + 1);
        for (int i = 0; i < valid; ++i) {
          float* cell = cells[i % kCopies] + first_cell[i] * kN;
          const auto o = hn::Set(d8, orientation[i]);
          for (int k = 0; k < kN; k += lanes8) {
            // Weight of bin k: 1 - circular distance to o, clipped at 0 (the linear split
            // between floor(o) and floor(o) + 1 mod 8).
            auto distance =
                hn::Abs(hn::Sub(hn::Add(bin_index, hn::Set(d8, static_cast<float>(k))), o));
            distance = hn::Min(distance, hn::Sub(hn::Set(d8, static_cast<float>(kN)), distance));
            const auto split = hn::Max(hn::Zero(d8), hn::Sub(hn::Set(d8, 1.0f), distance));
            float* c = cell + k;
            auto add = [&](int which, int at) {
              hn::StoreU(hn::MulAdd(hn::Set(d8, corner[which][i]), split, hn::LoadU(d8, c + at)),
                         d8, c + at);
            };
            add(0, 0);
            add(1, kN);
            add(2, kGrid * kN);
            add(3, kGrid * kN + kN);
          }
        }
      }
    }
  }
  // Sum the copies, drop the border cells.
  for (int i = 0; i < kD; ++i) {
    for (int j = 0; j < kD; ++j) {
      const int cell = ((i + 1) * kGrid + (j + 1)) * kN;
      for (int k = 0; k < kN; ++k) {
        float v = 0;
        for (int c = 0; c < kCopies; ++c) v += cells[c][cell + k];
        descriptor[(i * kD + j) * kN + k] = v;
      }
    }
  }
}

const char* TargetNameImpl() { return hwy::TargetName(HWY_TARGET); }

}  // namespace HWY_NAMESPACE
}  // namespace sextant::sift
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace sextant::sift {

HWY_EXPORT(GaussianBlurImpl);
HWY_EXPORT(FindExtremaInRowImpl);
HWY_EXPORT(OrientationHistogramImpl);
HWY_EXPORT(DescriptorHistogramImpl);
HWY_EXPORT(TargetNameImpl);

void GaussianBlur(const Plane& src, const float* kernel, int radius, const BlurScratch& scratch,
                  const Plane& dst, const Plane* dog, int y_begin, int y_end) {
  HWY_DYNAMIC_DISPATCH(GaussianBlurImpl)(src, kernel, radius, scratch, dst, dog, y_begin, y_end);
}

int FindExtremaInRow(const Plane& below, const Plane& layer, const Plane& above, int y, int x_begin,
                     int x_end, float threshold, std::int32_t* out) {
  return HWY_DYNAMIC_DISPATCH(FindExtremaInRowImpl)(below, layer, above, y, x_begin, x_end,
                                                    threshold, out);
}

void OrientationHistogram(const Plane& gauss, float x, float y, int radius, float sigma, int bins,
                          const KeypointScratch& scratch, float* hist) {
  HWY_DYNAMIC_DISPATCH(OrientationHistogramImpl)(gauss, x, y, radius, sigma, bins, scratch, hist);
}

void DescriptorHistogram(const Plane& gauss, float x, float y, float angle_turns, float hist_width,
                         int radius, const KeypointScratch& scratch, float* descriptor) {
  HWY_DYNAMIC_DISPATCH(DescriptorHistogramImpl)
  (gauss, x, y, angle_turns, hist_width, radius, scratch, descriptor);
}

const char* TargetName() { return HWY_DYNAMIC_DISPATCH(TargetNameImpl)(); }

}  // namespace sextant::sift
#endif  // HWY_ONCE
