// sextant-sift: Lowe's SIFT with OpenCV's conventions, octave by octave. The vectorised loops
// are in sift_kernels.cc; this file holds the buffers, the scalar refinement of the few
// candidates, orientation peaks, selection and descriptor normalisation.
#include "sextant/features/sextant_sift.h"

#include <fmt/format.h>

#include <algorithm>
#include <cfloat>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <new>
#include <opencv2/core.hpp>
#include <vector>

#include "sextant/core/error.h"
#include "sextant/core/huge_pages.h"
#include "sextant/core/parallel.h"
#include "sift_kernels.h"

namespace sextant {
namespace {

using sift::Plane;
using Clock = std::chrono::steady_clock;

// Lowe's and OpenCV's constants (OpenCV's names in brackets).
constexpr int kBorder = 5;                 // SIFT_IMG_BORDER: no extrema closer to the edge
constexpr int kMaxInterpolationSteps = 5;  // SIFT_MAX_INTERP_STEPS
constexpr int kMaxThreads = 8;
// Below these, one thread is faster than a hand-off (a few microseconds).
constexpr int kMinRowsPerPart = 32;
constexpr std::size_t kMinKeypointsPerPart = 16;
constexpr float kInputBlur = 0.5f;             // SIFT_INIT_SIGMA: blur assumed in the input
constexpr int kOrientationBins = 36;           // SIFT_ORI_HIST_BINS
constexpr float kOrientationSigma = 1.5f;      // SIFT_ORI_SIG_FCTR, times the keypoint scale
constexpr float kOrientationRadius = 4.5f;     // SIFT_ORI_RADIUS, times the keypoint scale
constexpr float kOrientationPeakRatio = 0.8f;  // SIFT_ORI_PEAK_RATIO
constexpr float kDescriptorBinWidth = 3.0f;    // SIFT_DESCR_SCL_FCTR, times the keypoint scale
constexpr int kDescriptorWidth = 4;            // SIFT_DESCR_WIDTH
constexpr float kDescriptorClip = 0.2f;        // SIFT_DESCR_MAG_THR
constexpr float kDescriptorBytes = 512.0f;     // SIFT_INT_DESCR_FCTR
constexpr int kMinImageSide = 16;
constexpr std::ptrdiff_t kRowAlign = 64;  // floats: a whole vector of any target
constexpr std::ptrdiff_t kGuard = 64;     // floats readable before and after each plane

// Half of a normalised Gaussian kernel, taps[0] the centre, sized as OpenCV sizes float
// kernels (radius about 4 sigma) so that the blurs match its GaussianBlur.
struct GaussianKernel {
  std::vector<float> taps;
  int radius = 0;
};

GaussianKernel MakeGaussianKernel(double sigma) {
  const int size = static_cast<int>(std::lrint(sigma * 4 * 2 + 1)) | 1;
  GaussianKernel k;
  k.radius = size / 2;
  std::vector<double> full(static_cast<std::size_t>(size));
  double sum = 0;
  for (int i = 0; i < size; ++i) {
    const double x = i - k.radius;
    full[static_cast<std::size_t>(i)] = std::exp(-x * x / (2 * sigma * sigma));
    sum += full[static_cast<std::size_t>(i)];
  }
  for (int j = 0; j <= k.radius; ++j) {
    k.taps.push_back(static_cast<float>(full[static_cast<std::size_t>(k.radius + j)] / sum));
  }
  return k;
}

std::ptrdiff_t RoundUp(std::ptrdiff_t n, std::ptrdiff_t multiple) {
  return (n + multiple - 1) / multiple * multiple;
}

struct FreeDeleter {
  void operator()(float* p) const { std::free(p); }
};
using Arena = std::unique_ptr<float, FreeDeleter>;

// Uninitialised floats in 2 MB aligned, huge-page-advised memory. The buffers of a 3072x2048
// image take about 300 MB; zeroed and faulted in 4 KB pages they made the first Extract of a
// fresh extractor 1.1 s against 0.2 s for the next ones (this VM), 0.65 s with this.
Arena AllocateArena(std::size_t floats) {
  constexpr std::size_t kHugePage = std::size_t{2} << 20;
  const auto bytes = static_cast<std::size_t>(RoundUp(
      static_cast<std::ptrdiff_t>(floats * sizeof(float)), static_cast<std::ptrdiff_t>(kHugePage)));
  void* p = std::aligned_alloc(kHugePage, bytes);
  if (p == nullptr) throw std::bad_alloc();
  AdviseHugePages(p, bytes);
  return Arena(static_cast<float*>(p));
}

std::string_view NormalizationName(DescriptorNormalization n) {
  return n == DescriptorNormalization::kRootSift ? "rootsift" : "sift";
}

// A refined scale-space extremum of one octave, before orientation assignment.
struct Extremum {
  float x, y;          // octave pixels
  float scale;         // Lowe's sigma in octave pixels (OpenCV's size / 2)
  float response;      // |interpolated DoG|, image units / 255
  std::int16_t layer;  // Gaussian layer its gradients come from
};

// A keypoint with what its descriptor needs.
struct Detection {
  Keypoint keypoint;  // image pixels, OpenCV's size and angle
  float octave_x, octave_y, octave_scale;
  std::int16_t octave, layer;
};

bool StrongerFirst(const Detection& a, const Detection& b) {
  const Keypoint &p = a.keypoint, &q = b.keypoint;
  if (p.response != q.response) return p.response > q.response;
  if (p.y != q.y) return p.y < q.y;
  if (p.x != q.x) return p.x < q.x;
  if (p.scale != q.scale) return p.scale < q.scale;
  return p.orientation < q.orientation;
}

bool SameKeypoint(const Detection& a, const Detection& b) {
  const Keypoint &p = a.keypoint, &q = b.keypoint;
  return p.x == q.x && p.y == q.y && p.scale == q.scale && p.orientation == q.orientation;
}

// Solves H x = b by Gaussian elimination with partial pivoting; like OpenCV's LU, a pivot below
// 10 FLT_EPSILON counts as singular and gives x = 0.
void Solve3(float h[3][3], const float b[3], float x[3]) {
  float a[3][4];
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) a[i][j] = h[i][j];
    a[i][3] = b[i];
  }
  for (int k = 0; k < 3; ++k) {
    int pivot = k;
    for (int i = k + 1; i < 3; ++i) {
      if (std::abs(a[i][k]) > std::abs(a[pivot][k])) pivot = i;
    }
    if (std::abs(a[pivot][k]) < FLT_EPSILON * 10) {
      x[0] = x[1] = x[2] = 0;
      return;
    }
    if (pivot != k) std::swap(a[pivot], a[k]);
    for (int i = k + 1; i < 3; ++i) {
      const float f = a[i][k] / a[k][k];
      for (int j = k; j < 4; ++j) a[i][j] -= f * a[k][j];
    }
  }
  for (int i = 2; i >= 0; --i) {
    float s = a[i][3];
    for (int j = i + 1; j < 3; ++j) s -= a[i][j] * x[j];
    x[i] = s / a[i][i];
  }
}

}  // namespace

const char* SextantSiftInstructionSet() { return sift::TargetName(); }

void SextantSiftOptions::Check() const {
  if (first_octave < -1 || first_octave > 1) {
    throw InputError(
        fmt::format("sextant_sift.first_octave must be -1 (image doubled), 0 (full "
                    "resolution) or 1 (halved), got {}",
                    first_octave));
  }
  if (threads < 1 || threads > kMaxThreads) {
    throw InputError(
        fmt::format("sextant_sift.threads must be in [1, {}], got {}", kMaxThreads, threads));
  }
}

struct SextantSiftExtractor::State {
  ExtractorOptions options;
  int layers = 3;  // s
  float sigma = 1.6f;
  float prefilter = 0;                        // |DoG| a candidate must exceed, grey levels
  GaussianKernel base_kernel;                 // from the assumed input blur to sigma
  std::vector<GaussianKernel> layer_kernels;  // [i]: Gaussian layer i-1 to layer i
  int max_radius = 0;                         // of every blur kernel
  int max_window = 0;                         // of every orientation and descriptor window

  // Sized for the last image size.
  int width = -1, height = -1;
  int num_octaves = 0;
  std::vector<int> octave_width, octave_height;
  std::vector<std::ptrdiff_t> octave_stride;
  Arena arena;
  std::size_t arena_bytes = 0;
  // Gaussian layers 1..s of every octave stay until the descriptors are made; layers 0, s+1,
  // s+2 and the DoG planes have octave-0 capacity and serve every octave in turn.
  std::vector<float*> kept;       // [octave * layers + layer - 1], own size
  std::vector<float*> transient;  // layers 0, s+1, s+2
  std::vector<float*> dog;
  // Per part of the work (threads): a blur's ring of rows, a keypoint's weights.
  std::unique_ptr<ForkJoin> team;  // null with one thread
  std::vector<sift::BlurScratch> blur_scratch;
  std::vector<std::vector<const float*>> blur_rows;
  std::vector<std::int32_t> candidates;
  std::vector<std::vector<float>> weights_x, weights_y;
  std::vector<Extremum> extrema;
  std::vector<Detection> detections;
  std::vector<std::uint32_t> order;  // of description
  SiftStageTimes times;

  explicit State(const ExtractorOptions& o) : options(o) {
    layers = o.num_octave_layers;
    sigma = static_cast<float>(o.sigma);
    prefilter = static_cast<float>(0.5 * o.contrast_threshold / layers * 255);
    // The blur the base already has, in its own pixels: doubled, the input's twice; halved by
    // 2x2 means, half the input's with the mean's own (a box one base pixel wide: 1/12).
    const int first = o.sextant_sift.first_octave;
    const double input_blur = first < 0    ? 2 * kInputBlur
                              : first == 0 ? kInputBlur
                                           : std::sqrt(0.25 * kInputBlur * kInputBlur + 1.0 / 12);
    base_kernel =
        MakeGaussianKernel(std::sqrt(std::max(o.sigma * o.sigma - input_blur * input_blur, 0.01)));
    max_radius = base_kernel.radius;
    const double k = std::pow(2.0, 1.0 / layers);
    layer_kernels.resize(static_cast<std::size_t>(layers + 3));
    for (int i = 1; i < layers + 3; ++i) {
      const double previous = std::pow(k, i - 1) * o.sigma, total = previous * k;
      layer_kernels[static_cast<std::size_t>(i)] =
          MakeGaussianKernel(std::sqrt(total * total - previous * previous));
      max_radius = std::max(max_radius, layer_kernels[static_cast<std::size_t>(i)].radius);
    }
    // A refined extremum stays below layer s + 1/2, so its scale below sigma 2^(1 + 1/2s).
    const double max_scale = o.sigma * std::pow(2.0, 1.0 + 0.5 / layers);
    max_window =
        static_cast<int>(std::ceil(std::max(
            kDescriptorBinWidth * max_scale * std::sqrt(2.0) * (kDescriptorWidth + 1) * 0.5,
            kOrientationRadius * max_scale))) +
        2;
    detections.reserve(4096);
    order.reserve(4096);
    extrema.reserve(2048);
    const int parts = o.sextant_sift.threads;
    if (parts > 1) team = std::make_unique<ForkJoin>(parts);
    blur_scratch.resize(static_cast<std::size_t>(parts));
    blur_rows.resize(static_cast<std::size_t>(parts));
    weights_x.resize(static_cast<std::size_t>(parts));
    weights_y.resize(static_cast<std::size_t>(parts));
  }
  int parts() const { return team ? team->parts() : 1; }
  sift::KeypointScratch Weights(int part) {
    const auto p = static_cast<std::size_t>(part);
    return {weights_x[p].data(), weights_y[p].data()};
  }
  // dst (and dog) = src blurred by k, the rows split between the parts on planes tall enough
  // for a hand-off to pay.
  void Blur(const Plane& src, const GaussianKernel& k, const Plane& dst, const Plane* dog_out) {
    if (parts() == 1 || src.height < kMinRowsPerPart * parts()) {
      sift::GaussianBlur(src, k.taps.data(), k.radius, blur_scratch[0], dst, dog_out, 0,
                         src.height);
      return;
    }
    auto part = [&](int p) {
      const int n = parts();
      sift::GaussianBlur(src, k.taps.data(), k.radius, blur_scratch[static_cast<std::size_t>(p)],
                         dst, dog_out, src.height * p / n, src.height * (p + 1) / n);
    };
    team->Run(part);
  }

  Plane OctavePlane(float* data, int octave) const {
    const auto o = static_cast<std::size_t>(octave);
    return {data, octave_width[o], octave_height[o], octave_stride[o]};
  }
  Plane Gauss(int octave, int layer) const {
    if (layer >= 1 && layer <= layers) {
      return OctavePlane(kept[static_cast<std::size_t>(octave * layers + layer - 1)], octave);
    }
    return OctavePlane(transient[static_cast<std::size_t>(layer == 0 ? 0 : layer - layers)],
                       octave);
  }
  Plane Dog(int octave, int layer) const {
    return OctavePlane(dog[static_cast<std::size_t>(layer)], octave);
  }

  void Resize(int new_width, int new_height);
  void BuildBase(const cv::Mat& gray);
  void BuildOctave(int octave);
  void DetectOctave(int octave);
  bool Refine(int octave, int* layer, int* row, int* col, float offset[3], float* contrast) const;
  void AssignOrientations(int octave);
  void Describe(const Detection& d, const sift::KeypointScratch& scratch, std::uint8_t* out) const;
};

void SextantSiftExtractor::State::Resize(int new_width, int new_height) {
  width = new_width;
  height = new_height;
  const int first = options.sextant_sift.first_octave;
  const int w0 = first < 0 ? 2 * width : first == 0 ? width : width / 2;
  const int h0 = first < 0 ? 2 * height : first == 0 ? height : height / 2;
  num_octaves = std::max(
      1, static_cast<int>(std::lrint(std::log2(static_cast<double>(std::min(w0, h0))) - 2)));
  octave_width.assign(1, w0);
  octave_height.assign(1, h0);
  for (int o = 1; o < num_octaves; ++o) {
    octave_width.push_back(octave_width.back() / 2);
    octave_height.push_back(octave_height.back() / 2);
  }
  octave_stride.clear();
  for (int o = 0; o < num_octaves; ++o) {
    octave_stride.push_back(RoundUp(octave_width[static_cast<std::size_t>(o)], kRowAlign));
  }
  auto plane_floats = [&](int o) {
    return octave_stride[static_cast<std::size_t>(o)] * octave_height[static_cast<std::size_t>(o)] +
           2 * kGuard;
  };
  const std::ptrdiff_t big = plane_floats(0);
  const int dog_count = layers + 2;
  std::ptrdiff_t total = big * (3 + dog_count);
  for (int o = 0; o < num_octaves; ++o) total += layers * plane_floats(o);
  const std::ptrdiff_t ring_stride = octave_stride[0];
  const std::ptrdiff_t ring = (2 * max_radius + 1) * ring_stride;
  const std::ptrdiff_t padded = ring_stride + 2 * max_radius + kRowAlign;
  total += (ring + padded) * parts() + kRowAlign;
  // Never read before written, except the junk lanes past a row's end, which are masked out.
  arena.reset();
  arena = AllocateArena(static_cast<std::size_t>(total));
  arena_bytes = static_cast<std::size_t>(total) * sizeof(float);
  float* next = arena.get();
  auto take = [&](std::ptrdiff_t n) {
    float* p = next + kGuard;
    next += n;
    return p;
  };
  transient.clear();
  dog.clear();
  kept.clear();
  for (int i = 0; i < 3; ++i) transient.push_back(take(big));
  for (int i = 0; i < dog_count; ++i) dog.push_back(take(big));
  for (int o = 0; o < num_octaves; ++o) {
    for (int l = 0; l < layers; ++l) kept.push_back(take(plane_floats(o)));
  }
  for (std::size_t p = 0; p < blur_scratch.size(); ++p) {
    blur_scratch[p].ring = next;
    next += ring;
    blur_scratch[p].padded_row = next;
    next += padded;
    blur_scratch[p].ring_stride = ring_stride;
    blur_rows[p].assign(static_cast<std::size_t>(2 * max_radius + 1), nullptr);
    blur_scratch[p].rows = blur_rows[p].data();
    weights_x[p].assign(static_cast<std::size_t>(2 * max_window + 1 + kRowAlign), 0.0f);
    weights_y[p].assign(weights_x[p].size(), 0.0f);
  }
  candidates.assign(static_cast<std::size_t>(octave_stride[0] + kRowAlign), 0);
}

void SextantSiftExtractor::State::BuildBase(const cv::Mat& gray) {
  const Plane base = Gauss(0, 1);  // free until layer 1 is blurred from layer 0
  if (options.sextant_sift.first_octave == 0) {
    for (int y = 0; y < height; ++y) {
      const std::uint8_t* in = gray.ptr<std::uint8_t>(y);
      float* out = base.Row(y);
      for (int x = 0; x < width; ++x) out[x] = in[x];
    }
  } else if (options.sextant_sift.first_octave > 0) {
    // Halved by the mean of each 2x2 block: base pixel x covers image pixels 2x and 2x + 1, so
    // image coordinates are 2 x + 1/2 (ImageFromBase).
    for (int y = 0; y < base.height; ++y) {
      const std::uint8_t* a = gray.ptr<std::uint8_t>(2 * y);
      const std::uint8_t* b = gray.ptr<std::uint8_t>(2 * y + 1);
      float* out = base.Row(y);
      for (int x = 0; x < base.width; ++x) {
        out[x] = 0.25f * (static_cast<float>(a[2 * x]) + a[2 * x + 1] + b[2 * x] + b[2 * x + 1]);
      }
    }
  } else {
    // Doubled by linear interpolation between samples: pixel 2x of the base is pixel x of the
    // image, so image coordinates are base coordinates / 2 exactly.
    for (int y = 0; y < height; ++y) {
      const std::uint8_t* in = gray.ptr<std::uint8_t>(y);
      float* out = base.Row(2 * y);
      for (int x = 0; x < width; ++x) {
        const float a = in[x], b = in[std::min(x + 1, width - 1)];
        out[2 * x] = a;
        out[2 * x + 1] = 0.5f * (a + b);
      }
    }
    for (int y = 0; y < height; ++y) {
      const float* a = base.Row(2 * y);
      const float* b = base.Row(2 * std::min(y + 1, height - 1));
      float* out = base.Row(2 * y + 1);
      for (int x = 0; x < base.width; ++x) out[x] = 0.5f * (a[x] + b[x]);
    }
  }
  Blur(base, base_kernel, Gauss(0, 0), nullptr);
}

void SextantSiftExtractor::State::BuildOctave(int octave) {
  if (octave > 0) {
    // Layer s of the previous octave has twice sigma: every second pixel is the next base.
    const Plane from = Gauss(octave - 1, layers), to = Gauss(octave, 0);
    for (int y = 0; y < to.height; ++y) {
      const float* in = from.Row(2 * y);
      float* out = to.Row(y);
      for (int x = 0; x < to.width; ++x) out[x] = in[2 * x];
    }
  }
  for (int i = 1; i < layers + 3; ++i) {
    const GaussianKernel& k = layer_kernels[static_cast<std::size_t>(i)];
    const Plane dog_plane = Dog(octave, i - 1);
    Blur(Gauss(octave, i - 1), k, Gauss(octave, i), &dog_plane);
  }
}

// Lowe's quadratic fit of the DoG about a candidate (OpenCV's adjustLocalExtrema): moves to
// the neighbouring sample while the offset exceeds half a pixel, then rejects low contrast and
// edges. offset = (x, y, scale) from (col, row, layer).
bool SextantSiftExtractor::State::Refine(int octave, int* layer, int* row, int* col,
                                         float offset[3], float* contrast) const {
  constexpr float kImageScale = 1.0f / 255, kDeriv = 0.5f * kImageScale;
  constexpr float kSecond = kImageScale, kCross = 0.25f * kImageScale;
  const int w = octave_width[static_cast<std::size_t>(octave)];
  const int h = octave_height[static_cast<std::size_t>(octave)];
  const std::ptrdiff_t s = octave_stride[static_cast<std::size_t>(octave)];
  int l = *layer, r = *row, c = *col;
  float gradient[3] = {};
  float x[3] = {};
  int step = 0;
  for (; step < kMaxInterpolationSteps; ++step) {
    const float* cur = Dog(octave, l).Row(r) + c;
    const float* prev = Dog(octave, l - 1).Row(r) + c;
    const float* next = Dog(octave, l + 1).Row(r) + c;
    gradient[0] = (cur[1] - cur[-1]) * kDeriv;
    gradient[1] = (cur[s] - cur[-s]) * kDeriv;
    gradient[2] = (next[0] - prev[0]) * kDeriv;
    const float v2 = cur[0] * 2;
    const float dxx = (cur[1] + cur[-1] - v2) * kSecond;
    const float dyy = (cur[s] + cur[-s] - v2) * kSecond;
    const float dss = (next[0] + prev[0] - v2) * kSecond;
    const float dxy = (cur[s + 1] - cur[s - 1] - cur[-s + 1] + cur[-s - 1]) * kCross;
    const float dxs = (next[1] - next[-1] - prev[1] + prev[-1]) * kCross;
    const float dys = (next[s] - next[-s] - prev[s] + prev[-s]) * kCross;
    float hessian[3][3] = {{dxx, dxy, dxs}, {dxy, dyy, dys}, {dxs, dys, dss}};
    Solve3(hessian, gradient, x);
    for (float& v : x) v = -v;
    if (std::abs(x[0]) < 0.5f && std::abs(x[1]) < 0.5f && std::abs(x[2]) < 0.5f) break;
    constexpr float kFar = 1e6f;
    if (std::abs(x[0]) > kFar || std::abs(x[1]) > kFar || std::abs(x[2]) > kFar) return false;
    c += static_cast<int>(std::lrint(x[0]));
    r += static_cast<int>(std::lrint(x[1]));
    l += static_cast<int>(std::lrint(x[2]));
    if (l < 1 || l > layers || c < kBorder || c >= w - kBorder || r < kBorder || r >= h - kBorder) {
      return false;
    }
  }
  if (step >= kMaxInterpolationSteps) return false;
  const float* cur = Dog(octave, l).Row(r) + c;
  const float* prev = Dog(octave, l - 1).Row(r) + c;
  const float* next = Dog(octave, l + 1).Row(r) + c;
  gradient[0] = (cur[1] - cur[-1]) * kDeriv;
  gradient[1] = (cur[s] - cur[-s]) * kDeriv;
  gradient[2] = (next[0] - prev[0]) * kDeriv;
  const float t = gradient[0] * x[0] + gradient[1] * x[1] + gradient[2] * x[2];
  const float value = cur[0] * kImageScale + t * 0.5f;
  if (std::abs(value) * static_cast<float>(layers) <
      static_cast<float>(options.contrast_threshold)) {
    return false;
  }
  // Edges: the ratio of principal curvatures (trace^2 / det of the 2D Hessian).
  const float v2 = cur[0] * 2;
  const float dxx = (cur[1] + cur[-1] - v2) * kSecond;
  const float dyy = (cur[s] + cur[-s] - v2) * kSecond;
  const float dxy = (cur[s + 1] - cur[s - 1] - cur[-s + 1] + cur[-s - 1]) * kCross;
  const float trace = dxx + dyy, det = dxx * dyy - dxy * dxy;
  const float edge = static_cast<float>(options.edge_threshold);
  if (det <= 0 || trace * trace * edge >= (edge + 1) * (edge + 1) * det) return false;
  *layer = l;
  *row = r;
  *col = c;
  std::copy(x, x + 3, offset);
  *contrast = std::abs(value);
  return true;
}

void SextantSiftExtractor::State::DetectOctave(int octave) {
  extrema.clear();
  const Plane first = Dog(octave, 0);
  if (first.width <= 2 * kBorder || first.height <= 2 * kBorder) return;
  for (int l = 1; l <= layers; ++l) {
    const Plane below = Dog(octave, l - 1), here = Dog(octave, l), above = Dog(octave, l + 1);
    for (int y = kBorder; y < here.height - kBorder; ++y) {
      const int n = sift::FindExtremaInRow(below, here, above, y, kBorder, here.width - kBorder,
                                           prefilter, candidates.data());
      for (int i = 0; i < n; ++i) {
        int layer = l, row = y, col = candidates[static_cast<std::size_t>(i)];
        float offset[3], contrast;
        if (!Refine(octave, &layer, &row, &col, offset, &contrast)) continue;
        const float scale = sigma * std::pow(2.0f, (static_cast<float>(layer) + offset[2]) /
                                                       static_cast<float>(layers));
        extrema.push_back({static_cast<float>(col) + offset[0], static_cast<float>(row) + offset[1],
                           scale, contrast, static_cast<std::int16_t>(layer)});
      }
    }
  }
}

void SextantSiftExtractor::State::AssignOrientations(int octave) {
  const float to_image = std::ldexp(1.0f, octave + options.sextant_sift.first_octave);
  // A halved base's pixel 0 is centred between the image's pixels 0 and 1.
  const float shift = options.sextant_sift.first_octave > 0 ? 0.5f : 0.0f;
  const sift::KeypointScratch scratch = Weights(0);
  float raw[kOrientationBins], hist[kOrientationBins];
  for (const Extremum& e : extrema) {
    sift::OrientationHistogram(Gauss(octave, e.layer), e.x, e.y,
                               static_cast<int>(std::lrint(kOrientationRadius * e.scale)),
                               kOrientationSigma * e.scale, kOrientationBins, scratch, raw);
    // Smoothed by [1 4 6 4 1] / 16, circularly (OpenCV's calcOrientationHist).
    float peak = 0;
    for (int i = 0; i < kOrientationBins; ++i) {
      auto at = [&](int j) { return raw[(j + kOrientationBins) % kOrientationBins]; };
      hist[i] = (at(i - 2) + at(i + 2)) * (1.f / 16) + (at(i - 1) + at(i + 1)) * (4.f / 16) +
                at(i) * (6.f / 16);
      peak = std::max(peak, hist[i]);
    }
    const float threshold = peak * kOrientationPeakRatio;
    for (int j = 0; j < kOrientationBins; ++j) {
      const int left = j > 0 ? j - 1 : kOrientationBins - 1;
      const int right = j < kOrientationBins - 1 ? j + 1 : 0;
      if (!(hist[j] > hist[left] && hist[j] > hist[right] && hist[j] >= threshold)) continue;
      // Parabola through the peak and its neighbours.
      float bin = static_cast<float>(j) +
                  0.5f * (hist[left] - hist[right]) / (hist[left] - 2 * hist[j] + hist[right]);
      if (bin < 0) bin += kOrientationBins;
      if (bin >= kOrientationBins) bin -= kOrientationBins;
      float degrees = 360.f - (360.f / kOrientationBins) * bin;
      if (std::abs(degrees - 360.f) < FLT_EPSILON) degrees = 0;
      Detection d;
      d.keypoint = {e.x * to_image + shift, e.y * to_image + shift, 2 * e.scale * to_image, degrees,
                    e.response};
      d.octave_x = e.x;
      d.octave_y = e.y;
      d.octave_scale = e.scale;
      d.octave = static_cast<std::int16_t>(octave);
      d.layer = e.layer;
      detections.push_back(d);
    }
  }
}

void SextantSiftExtractor::State::Describe(const Detection& d, const sift::KeypointScratch& scratch,
                                           std::uint8_t* out) const {
  const Plane gauss = Gauss(d.octave, d.layer);
  const float hist_width = kDescriptorBinWidth * d.octave_scale;
  int radius = static_cast<int>(
      std::lrint(hist_width * 1.4142135623730951f * (kDescriptorWidth + 1) * 0.5f));
  radius = std::min(radius,
                    static_cast<int>(std::sqrt(static_cast<double>(gauss.width) * gauss.width +
                                               static_cast<double>(gauss.height) * gauss.height)));
  float degrees = 360.f - d.keypoint.orientation;
  if (std::abs(degrees - 360.f) < FLT_EPSILON) degrees = 0;
  float v[kDescriptorSize];
  sift::DescriptorHistogram(gauss, d.octave_x, d.octave_y, degrees / 360.f, hist_width, radius,
                            scratch, v);
  // Normalise, clip at 0.2, renormalise, bytes at 512 per unit length (OpenCV's scale).
  float norm2 = 0;
  for (float x : v) norm2 += x * x;
  const float clip = std::sqrt(norm2) * kDescriptorClip;
  norm2 = 0;
  for (float& x : v) {
    x = std::min(x, clip);
    norm2 += x * x;
  }
  const float scale = kDescriptorBytes / std::max(std::sqrt(norm2), FLT_EPSILON);
  for (int i = 0; i < kDescriptorSize; ++i) {
    out[i] = static_cast<std::uint8_t>(std::clamp(std::lrint(v[i] * scale), 0L, 255L));
  }
  if (options.normalization == DescriptorNormalization::kRootSift) {
    std::uint8_t sift[kDescriptorSize];
    std::copy(out, out + kDescriptorSize, sift);
    RootSiftFromSift(sift, out);
  }
}

SextantSiftExtractor::SextantSiftExtractor(const ExtractorOptions& options) {
  options.Check();
  if (options.implementation != kSextantSiftName) {
    throw InputError(fmt::format("implementation: SextantSiftExtractor made for '{}' (expected {})",
                                 options.implementation, kSextantSiftName));
  }
  state_ = std::make_unique<State>(options);
}

SextantSiftExtractor::~SextantSiftExtractor() = default;

ExtractorInfo SextantSiftExtractor::Info() const {
  const ExtractorOptions& o = state_->options;
  // max_features changes which keypoints exist, not what a descriptor means: not recorded.
  return {kSextantSiftName, kSextantSiftVersion,
          fmt::format("first_octave={};layers={};contrast={};edge={};sigma={};descriptor={}",
                      o.sextant_sift.first_octave, o.num_octave_layers, o.contrast_threshold,
                      o.edge_threshold, o.sigma, NormalizationName(o.normalization))};
}

const SiftStageTimes& SextantSiftExtractor::last_stage_times() const { return state_->times; }

std::size_t SextantSiftExtractor::buffer_bytes() const { return state_->arena_bytes; }

void SextantSiftExtractor::Extract(const cv::Mat& gray, Features* features) {
  State& s = *state_;
  s.times = {};
  if (gray.empty()) {
    features->Clear();
    return;
  }
  if (gray.type() != CV_8UC1) {
    throw InputError(fmt::format(
        "sextant-sift: the image must be 8-bit single-channel (CV_8UC1), got {} ({}x{})",
        cv::typeToString(gray.type()), gray.cols, gray.rows));
  }
  if (std::min(gray.cols, gray.rows) < kMinImageSide) {
    features->Clear();
    return;
  }
  if (gray.cols != s.width || gray.rows != s.height) s.Resize(gray.cols, gray.rows);
  s.detections.clear();

  auto since = [](Clock::time_point t) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
  };
  auto t = Clock::now();
  s.BuildBase(gray);
  s.times.pyramid_ms += since(t);
  for (int o = 0; o < s.num_octaves; ++o) {
    t = Clock::now();
    s.BuildOctave(o);
    s.times.pyramid_ms += since(t);
    t = Clock::now();
    s.DetectOctave(o);
    s.times.detection_ms += since(t);
    t = Clock::now();
    s.AssignOrientations(o);
    s.times.orientation_ms += since(t);
  }

  t = Clock::now();
  std::sort(s.detections.begin(), s.detections.end(), StrongerFirst);
  s.detections.erase(std::unique(s.detections.begin(), s.detections.end(), SameKeypoint),
                     s.detections.end());
  std::size_t n = s.detections.size();
  if (s.options.max_features > 0) {
    n = std::min(n, static_cast<std::size_t>(s.options.max_features));
  }
  features->keypoints.resize(n);
  features->descriptors.resize(n * kDescriptorSize);
  // Described in scan order (octave, layer, row), not by strength: neighbouring keypoints share
  // gradient rows, which then stay in cache.
  s.order.resize(n);
  for (std::size_t i = 0; i < n; ++i) s.order[i] = static_cast<std::uint32_t>(i);
  std::sort(s.order.begin(), s.order.end(), [&](std::uint32_t a, std::uint32_t b) {
    const Detection &p = s.detections[a], &q = s.detections[b];
    if (p.octave != q.octave) return p.octave < q.octave;
    if (p.layer != q.layer) return p.layer < q.layer;
    if (p.octave_y != q.octave_y) return p.octave_y < q.octave_y;
    return a < b;
  });
  // Each part takes a run of the scan order (neighbours stay together).
  auto describe = [&](int part) {
    const std::size_t parts = static_cast<std::size_t>(s.parts());
    const sift::KeypointScratch scratch = s.Weights(part);
    const std::size_t begin = n * static_cast<std::size_t>(part) / parts;
    const std::size_t end = n * static_cast<std::size_t>(part + 1) / parts;
    for (std::size_t j = begin; j < end; ++j) {
      const std::uint32_t i = s.order[j];
      features->keypoints[i] = s.detections[i].keypoint;
      s.Describe(s.detections[i], scratch, features->descriptors.data() + i * kDescriptorSize);
    }
  };
  if (s.team && n >= kMinKeypointsPerPart * static_cast<std::size_t>(s.parts())) {
    s.team->Run(describe);
  } else {
    for (int part = 0; part < s.parts(); ++part) describe(part);
  }
  s.times.descriptor_ms += since(t);
}

}  // namespace sextant
