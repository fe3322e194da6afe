#include "sextant/synth/scene.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <string>

#include "sextant/core/error.h"
#include "sextant/synth/random.h"

namespace sextant::synth {
namespace {

constexpr double kPi = std::numbers::pi;

// HSV (h in [0, 1), s, v in [0, 1]) to BGR in [0, 1].
Eigen::Vector3d BgrFromHsv(double h, double s, double v) {
  const double h6 = (h - std::floor(h)) * 6.0;
  const int sector = static_cast<int>(h6) % 6;
  const double f = h6 - std::floor(h6);
  const double p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  Eigen::Vector3d rgb;
  switch (sector) {
    case 0:
      rgb = {v, t, p};
      break;
    case 1:
      rgb = {q, v, p};
      break;
    case 2:
      rgb = {p, v, t};
      break;
    case 3:
      rgb = {p, q, v};
      break;
    case 4:
      rgb = {t, p, v};
      break;
    default:
      rgb = {v, p, q};
      break;
  }
  return {rgb.z(), rgb.y(), rgb.x()};
}

cv::Scalar ScalarFromBgr(const Eigen::Vector3d& c) {
  return {255 * c.x(), 255 * c.y(), 255 * c.z()};
}

// Value noise: hashed lattice values in [0, 1), interpolated with a smoothstep.
double LatticeValue(std::uint64_t seed, std::int64_t ix, std::int64_t iy) {
  const std::uint64_t key =
      (static_cast<std::uint64_t>(ix) << 32) ^ (static_cast<std::uint64_t>(iy) & 0xffffffffULL);
  return static_cast<double>(HashMix(seed, key) >> 11) * 0x1.0p-53;
}

double ValueNoise(std::uint64_t seed, double x, double y) {
  const double fx = std::floor(x), fy = std::floor(y);
  const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy);
  double sx = x - fx, sy = y - fy;
  sx = sx * sx * (3 - 2 * sx);
  sy = sy * sy * (3 - 2 * sy);
  const double a = LatticeValue(seed, ix, iy), b = LatticeValue(seed, ix + 1, iy);
  const double c = LatticeValue(seed, ix, iy + 1), d = LatticeValue(seed, ix + 1, iy + 1);
  return (a + (b - a) * sx) * (1 - sy) + (c + (d - c) * sx) * sy;
}

struct TextureStyle {
  Eigen::Vector3d base, second;  // BGR in [0, 1], mixed by the coarse noise
  double shapes_per_kilotexel = 0;
  double texts_per_kilotexel = 0;
  double noise_scale = 1;  // cell sizes are multiplied by this
  double max_shape = 1e9;  // texels: the largest shape, whatever the face's size
};

std::string RandomString(Rng& rng) {
  static constexpr char kChars[] = "ABCDEFGHJKLMNPQRSTUVWXYZ0123456789#&%?@";
  std::string s;
  const int n = rng.Int(2, 7);
  for (int i = 0; i < n; ++i) s += kChars[rng.Int(0, static_cast<int>(sizeof(kChars)) - 2)];
  return s;
}

// Multi-scale value noise, then random shapes and printed characters: corners and blobs at
// many scales for SIFT, never two faces alike.
cv::Mat MakeTexture(Rng& rng, int cols, int rows, const TextureStyle& style) {
  cv::Mat tex(rows, cols, CV_8UC3);
  const std::uint64_t noise_seed = rng.Next();
  static constexpr double kCells[] = {48, 16, 6, 2.5};
  static constexpr double kAmplitudes[] = {0.5, 0.27, 0.15, 0.08};
  // Plain doubles in this loop: it runs over millions of texels, also in Debug builds.
  const double base[3] = {style.base.x(), style.base.y(), style.base.z()};
  const double delta[3] = {style.second.x() - base[0], style.second.y() - base[1],
                           style.second.z() - base[2]};
  double inverse_cells[4];
  for (int o = 0; o < 4; ++o) inverse_cells[o] = 1.0 / (kCells[o] * style.noise_scale);
  for (int y = 0; y < rows; ++y) {
    auto* row = tex.ptr<cv::Vec3b>(y);
    for (int x = 0; x < cols; ++x) {
      double n = 0;
      for (int o = 0; o < 4; ++o) {
        n += kAmplitudes[o] * ValueNoise(noise_seed + static_cast<std::uint64_t>(o),
                                         x * inverse_cells[o], y * inverse_cells[o]);
      }
      const double fine = ValueNoise(noise_seed + 7, x / 1.7, y / 1.7);
      const double mix = std::clamp(1.6 * n - 0.3, 0.0, 1.0);
      const double gain = 255.0 * (0.88 + 0.24 * fine);
      for (int k = 0; k < 3; ++k) {
        const double v = (base[k] + delta[k] * mix) * gain + 0.5;
        row[x][k] = static_cast<std::uint8_t>(v < 0 ? 0.0 : (v > 255 ? 255.0 : v));
      }
    }
  }
  const double kilotexels = cols * rows / 1000.0;
  const double min_side = std::min(cols, rows);
  // Several draws that feed one call are made one by one, the last argument's first: the order
  // of a call's arguments is unspecified (GCC takes them right to left on x86, left to right on
  // arm64), and a seed must give the same scene on every machine; this is the order in which
  // the x86 builds made the scenes so far.
  auto random_colour = [&] {
    const double v = rng.Bernoulli(0.5) ? rng.Uniform(0.05, 0.3) : rng.Uniform(0.7, 1.0);
    const double saturation = rng.Uniform(0.0, 0.9);
    const double hue = rng.Uniform();
    return ScalarFromBgr(BgrFromHsv(hue, saturation, v));
  };
  auto random_point = [&] {
    const int y = rng.Int(0, rows - 1);
    const int x = rng.Int(0, cols - 1);
    return cv::Point(x, y);
  };
  const int shapes = static_cast<int>(style.shapes_per_kilotexel * kilotexels + rng.Uniform());
  for (int i = 0; i < shapes; ++i) {
    // Sizes spread log-uniformly from 2 texels to a fifth of the face.
    const double max_size = std::max(3.0, std::min(style.max_shape, 0.2 * min_side));
    const int size = static_cast<int>(2.0 * std::pow(max_size / 2.0, rng.Uniform()));
    const cv::Scalar colour = random_colour();
    const cv::Point p = random_point();
    switch (rng.Int(0, 3)) {
      case 0:
        cv::circle(tex, p, size, colour, rng.Bernoulli(0.7) ? cv::FILLED : 1, cv::LINE_AA);
        break;
      case 1: {
        const int thickness = rng.Bernoulli(0.7) ? cv::FILLED : 1;
        const int height = rng.Int(1, size + 1);
        cv::rectangle(tex, p, p + cv::Point(size, height), colour, thickness, cv::LINE_AA);
        break;
      }
      case 2: {
        const double angle = rng.Uniform(0, 2 * kPi);
        const cv::Point q = p + cv::Point(static_cast<int>(3 * size * std::cos(angle)),
                                          static_cast<int>(3 * size * std::sin(angle)));
        cv::line(tex, p, q, colour, rng.Int(1, 3), cv::LINE_AA);
        break;
      }
      default: {
        std::vector<cv::Point> triangle = {p, p + cv::Point(rng.Int(-size, size), size),
                                           p + cv::Point(size, rng.Int(-size, size))};
        cv::fillConvexPoly(tex, triangle, colour, cv::LINE_AA);
        break;
      }
    }
  }
  const int texts = static_cast<int>(style.texts_per_kilotexel * kilotexels + rng.Uniform());
  static constexpr int kFonts[] = {cv::FONT_HERSHEY_SIMPLEX, cv::FONT_HERSHEY_DUPLEX,
                                   cv::FONT_HERSHEY_COMPLEX, cv::FONT_HERSHEY_TRIPLEX,
                                   cv::FONT_HERSHEY_PLAIN};
  for (int i = 0; i < texts; ++i) {
    // Character heights from 6 texels to a quarter of the face (Hershey fonts are ~22 px at 1).
    const double height =
        std::max(6.0, std::min(2 * style.max_shape, rng.Uniform(0.06, 0.25) * min_side));
    const double scale = height / 22.0;
    const int thickness = std::max(1, static_cast<int>(scale * rng.Uniform(1.0, 2.5)));
    const int y = rng.Int(0, rows - 1);
    const int x = rng.Int(-cols / 4, cols - 1);
    const cv::Scalar colour = random_colour();
    const int font = kFonts[rng.Int(0, 4)];
    const std::string text = RandomString(rng);
    cv::putText(tex, text, cv::Point(x, y), font, scale, colour, thickness, cv::LINE_AA);
  }
  return tex;
}

struct Placed {
  double x, y, radius, top;
  bool covered = false;  // something stands on it already
};

}  // namespace

void SceneOptions::Check() const {
  if (num_blocks < 0 || num_blocks > 200) throw InputError("num_blocks must be in [0, 200]");
  if (!(stacked_fraction >= 0 && stacked_fraction <= 0.9)) {
    throw InputError("stacked_fraction must be in [0, 0.9]");
  }
  if (!(block_texel >= 0.0001 && block_texel <= 0.01)) {
    throw InputError("block_texel must be in [0.0001, 0.01] metres");
  }
}

int Scene::Add(const Box& box) {
  Box b = box;
  b.cos_yaw = std::cos(b.yaw);
  b.sin_yaw = std::sin(b.yaw);
  const int index = static_cast<int>(boxes.size());
  boxes.push_back(b);
  if (b.kind == SurfaceKind::kBlock) {
    blocks_.push_back(index);
    // World bounds of the rotated box.
    const double ex = std::abs(b.cos_yaw) * b.half_size.x() + std::abs(b.sin_yaw) * b.half_size.y();
    const double ey = std::abs(b.sin_yaw) * b.half_size.x() + std::abs(b.cos_yaw) * b.half_size.y();
    const Eigen::Vector3d e(ex, ey, b.half_size.z());
    blocks_min_ = blocks_min_.cwiseMin(b.centre - e);
    blocks_max_ = blocks_max_.cwiseMax(b.centre + e);
  } else {
    large_.push_back(index);
  }
  return index;
}

namespace {

// Slab test in the box's frame; on a nearer hit than *t_best sets it and the entering face.
void IntersectBox(const Box& b, const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                  double t_min, double* t_best, int* face_best) {
  const Eigen::Vector3d ow = origin - b.centre;
  const double o[3] = {b.cos_yaw * ow.x() + b.sin_yaw * ow.y(),
                       -b.sin_yaw * ow.x() + b.cos_yaw * ow.y(), ow.z()};
  const double d[3] = {b.cos_yaw * direction.x() + b.sin_yaw * direction.y(),
                       -b.sin_yaw * direction.x() + b.cos_yaw * direction.y(), direction.z()};
  double t_near = -1e300, t_far = 1e300;
  int face = -1;
  for (int a = 0; a < 3; ++a) {
    const double h = b.half_size[a];
    if (std::abs(d[a]) < 1e-300) {
      if (std::abs(o[a]) > h) return;
      continue;
    }
    const double inv = 1.0 / d[a];
    double t1 = (-h - o[a]) * inv, t2 = (h - o[a]) * inv;
    // Entering through the - side when moving toward +, and the other way round.
    const int entering = d[a] > 0 ? 2 * a + 1 : 2 * a;
    if (t1 > t2) std::swap(t1, t2);
    if (t1 > t_near) {
      t_near = t1;
      face = entering;
    }
    t_far = std::min(t_far, t2);
  }
  // A ray starting inside a box sees nothing of it (cameras are never inside boxes).
  if (t_near > t_far || t_near < t_min || t_near >= *t_best || face < 0) return;
  *t_best = t_near;
  *face_best = face;
}

bool HitsAabb(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, const Eigen::Vector3d& o,
              const Eigen::Vector3d& d, double t_best) {
  double t_near = -1e300, t_far = t_best;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-300) {
      if (o[a] < lo[a] || o[a] > hi[a]) return false;
      continue;
    }
    double t1 = (lo[a] - o[a]) / d[a], t2 = (hi[a] - o[a]) / d[a];
    if (t1 > t2) std::swap(t1, t2);
    t_near = std::max(t_near, t1);
    t_far = std::min(t_far, t2);
  }
  return t_near <= t_far && t_far >= 0;
}

}  // namespace

bool Scene::Intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, Hit* hit,
                      double t_min) const {
  double t_best = 1e300;
  int box_best = -1, face_best = -1;
  for (int i : large_) {
    int face = -1;
    const double before = t_best;
    IntersectBox(boxes[i], origin, direction, t_min, &t_best, &face);
    if (t_best < before) {
      box_best = i;
      face_best = face;
    }
  }
  if (!blocks_.empty() && HitsAabb(blocks_min_, blocks_max_, origin, direction, t_best)) {
    const double dd = direction.squaredNorm();
    for (int i : blocks_) {
      const Box& b = boxes[i];
      // Bounding-sphere rejection before the slab test.
      const Eigen::Vector3d oc = b.centre - origin;
      const double tc = oc.dot(direction) / dd;
      const double r2 = b.half_size.squaredNorm();
      if ((oc - tc * direction).squaredNorm() > r2) continue;
      int face = -1;
      const double before = t_best;
      IntersectBox(b, origin, direction, t_min, &t_best, &face);
      if (t_best < before) {
        box_best = i;
        face_best = face;
      }
    }
  }
  if (box_best < 0) return false;
  const Box& b = boxes[box_best];
  hit->t = t_best;
  hit->box = box_best;
  hit->face = face_best;
  hit->point = origin + t_best * direction;
  const Eigen::Vector3d ow = hit->point - b.centre;
  const Eigen::Vector3d local(b.cos_yaw * ow.x() + b.sin_yaw * ow.y(),
                              -b.sin_yaw * ow.x() + b.cos_yaw * ow.y(), ow.z());
  const int a = face_best / 2, u = (a + 1) % 3, v = (a + 2) % 3;
  hit->uv = {local[u] + b.half_size[u], local[v] + b.half_size[v]};
  hit->normal = FaceNormal(box_best, face_best);
  return true;
}

Eigen::Vector2d Scene::FaceSize(int box, int face) const {
  const int a = face / 2;
  const Eigen::Vector3d& h = boxes[box].half_size;
  return {2 * h[(a + 1) % 3], 2 * h[(a + 2) % 3]};
}

Eigen::Vector3d Scene::FacePoint(int box, int face, const Eigen::Vector2d& uv) const {
  const Box& b = boxes[box];
  const int a = face / 2, u = (a + 1) % 3, v = (a + 2) % 3;
  Eigen::Vector3d local;
  local[a] = face % 2 == 0 ? b.half_size[a] : -b.half_size[a];
  local[u] = uv.x() - b.half_size[u];
  local[v] = uv.y() - b.half_size[v];
  return b.centre + Eigen::Vector3d(b.cos_yaw * local.x() - b.sin_yaw * local.y(),
                                    b.sin_yaw * local.x() + b.cos_yaw * local.y(), local.z());
}

Eigen::Vector3d Scene::FaceNormal(int box, int face) const {
  const Box& b = boxes[box];
  Eigen::Vector3d local = Eigen::Vector3d::Zero();
  local[face / 2] = face % 2 == 0 ? 1.0 : -1.0;
  return {b.cos_yaw * local.x() - b.sin_yaw * local.y(),
          b.sin_yaw * local.x() + b.cos_yaw * local.y(), local.z()};
}

Eigen::Vector3d Scene::Albedo(const Hit& hit) const {
  const Texture& tex = textures[static_cast<std::size_t>(hit.SurfaceId())];
  const int cols = tex.bgr.cols, rows = tex.bgr.rows;
  // Texel (i, j) covers [i, i+1) * texel along u: its centre is at (i + 0.5) * texel.
  const double x = std::clamp(hit.uv.x() / tex.texel - 0.5, 0.0, cols - 1.0);
  const double y = std::clamp(hit.uv.y() / tex.texel - 0.5, 0.0, rows - 1.0);
  const int x0 = std::min(static_cast<int>(x), cols - 1),
            y0 = std::min(static_cast<int>(y), rows - 1);
  const int x1 = std::min(x0 + 1, cols - 1), y1 = std::min(y0 + 1, rows - 1);
  const double fx = x - x0, fy = y - y0;
  const auto* r0 = tex.bgr.ptr<cv::Vec3b>(y0);
  const auto* r1 = tex.bgr.ptr<cv::Vec3b>(y1);
  Eigen::Vector3d c;
  for (int k = 0; k < 3; ++k) {
    const double top = r0[x0][k] + (r0[x1][k] - r0[x0][k]) * fx;
    const double bottom = r1[x0][k] + (r1[x1][k] - r1[x0][k]) * fx;
    c[k] = (top + (bottom - top) * fy) / 255.0;
  }
  return c;
}

Eigen::Vector3d Scene::Shade(const Hit& hit) const {
  const double lambert = std::max(0.0, hit.normal.dot(light_direction));
  return Albedo(hit) * (ambient + diffuse * lambert);
}

Scene BuildScene(const SceneOptions& options) {
  options.Check();
  Scene scene;
  Rng rng(HashMix(options.seed, 0x5ce4e));
  const double texel = options.block_texel;

  // Adds a box with one texture per face; faces looking down get a token texture since no
  // camera looks up at them.
  auto add = [&](const Box& box, double face_texel, const TextureStyle& style) {
    const int index = scene.Add(box);
    for (int face = 0; face < 6; ++face) {
      const Eigen::Vector2d size = scene.FaceSize(index, face);
      Texture t;
      t.texel = face_texel;
      int cols = std::max(8, static_cast<int>(std::ceil(size.x() / face_texel)));
      int rows = std::max(8, static_cast<int>(std::ceil(size.y() / face_texel)));
      if (face == 5) {
        cols = rows = 8;
        t.texel = std::max(size.x(), size.y()) / 8;
      }
      // Textures draw from their own stream, so that the texel size changes no geometry.
      Rng texture_rng(HashMix(HashMix(options.seed, 0x7e47), 6 * index + face));
      t.bgr = MakeTexture(texture_rng, cols, rows, style);
      scene.textures.push_back(std::move(t));
    }
    return index;
  };

  TextureStyle floor_style{{0.42, 0.45, 0.47}, {0.25, 0.28, 0.3}, 0.15, 0.0, 2.0, 30};
  add({{0, 0, -0.775}, {2.5, 2.5, 0.025}, 0, SurfaceKind::kFloor}, 8 * texel, floor_style);

  TextureStyle wood{{0.35, 0.55, 0.75}, {0.18, 0.32, 0.5}, 0.8, 0.1, 1.5, 22};
  scene.table = add({{0, 0, -0.015}, {0.6, 0.4, 0.015}, 0, SurfaceKind::kTable}, 2 * texel, wood);
  TextureStyle leg_style{{0.2, 0.3, 0.4}, {0.1, 0.15, 0.2}, 0.2, 0.0, 1.0};
  for (double sx : {-1.0, 1.0}) {
    for (double sy : {-1.0, 1.0}) {
      add({{sx * 0.55, sy * 0.35, -0.39}, {0.025, 0.025, 0.36}, 0, SurfaceKind::kLeg}, 4 * texel,
          leg_style);
    }
  }
  const TextureStyle wall{{0.82, 0.85, 0.86}, {0.65, 0.72, 0.75}, 0.25, 0.03, 3.0, 60};
  if (options.walls || options.room) {
    add({{0, 1.01, 0.125}, {1.5, 0.01, 0.875}, 0, SurfaceKind::kWall}, 4 * texel, wall);
    add({{-1.21, 0, 0.125}, {0.01, 1.5, 0.875}, 0, SurfaceKind::kWall}, 4 * texel, wall);
  }

  // Blocks standing on the table, apart from each other, then blocks stacked on them.
  const int stacked = static_cast<int>(std::lround(options.stacked_fraction * options.num_blocks));
  const int on_table = options.num_blocks - stacked;
  std::vector<Placed> placed;
  auto block_style = [&] {
    const double hue = rng.Uniform();
    TextureStyle s;
    // One by one, the last argument's first (MakeTexture says why).
    const double base_value = rng.Uniform(0.55, 0.95);
    const double base_saturation = rng.Uniform(0.3, 0.9);
    s.base = BgrFromHsv(hue, base_saturation, base_value);
    const double second_value = rng.Uniform(0.25, 0.8);
    const double second_saturation = rng.Uniform(0.2, 1.0);
    const double second_hue = hue + rng.Uniform(-0.15, 0.15);
    s.second = BgrFromHsv(second_hue, second_saturation, second_value);
    s.shapes_per_kilotexel = rng.Uniform(0.4, 1.2);
    s.texts_per_kilotexel = rng.Uniform(0.05, 0.25);
    s.noise_scale = rng.Uniform(0.6, 1.4);
    return s;
  };
  for (int i = 0; i < on_table; ++i) {
    for (int attempt = 0; attempt < 400; ++attempt) {
      const Eigen::Vector3d half = RandomVector(rng, {0.015, 0.05}, {0.015, 0.05}, {0.01, 0.06});
      const double x = rng.Uniform(-0.42, 0.42), y = rng.Uniform(-0.28, 0.28);
      const double yaw = rng.Uniform(0, kPi / 2);
      const double radius = std::hypot(half.x(), half.y());
      const bool free = std::all_of(placed.begin(), placed.end(), [&](const Placed& p) {
        return std::hypot(p.x - x, p.y - y) > p.radius + radius + 0.012;
      });
      if (!free) continue;
      add({{x, y, half.z()}, half, yaw, SurfaceKind::kBlock}, texel, block_style());
      placed.push_back({x, y, radius, 2 * half.z()});
      break;
    }
  }
  const std::size_t ground = placed.size();
  for (int i = 0; i < stacked && ground > 0; ++i) {
    for (int attempt = 0; attempt < 50; ++attempt) {
      const std::size_t base_index =
          static_cast<std::size_t>(rng.Int(0, static_cast<int>(placed.size()) - 1));
      const Placed base = placed[base_index];
      if (base.covered) continue;
      const Box& base_box = scene.boxes[scene.boxes.size() - placed.size() + base_index];
      const double limit = 0.95 * std::min(base_box.half_size.x(), base_box.half_size.y());
      if (limit < 0.013 || base.top > 0.25) continue;
      const Eigen::Vector3d half = RandomVector(rng, {0.012, limit}, {0.012, limit}, {0.01, 0.04});
      const double radius = std::hypot(half.x(), half.y());
      // Inside the base's bounding circle, so that it cannot touch a neighbour.
      const double reach = std::max(0.0, base.radius - radius);
      const double angle = rng.Uniform(0, 2 * kPi), r = reach * rng.Uniform();
      const double x = base.x + r * std::cos(angle), y = base.y + r * std::sin(angle);
      const double yaw = base_box.yaw + rng.Uniform(-0.4, 0.4);
      add({{x, y, base.top + half.z()}, half, yaw, SurfaceKind::kBlock}, texel, block_style());
      placed[base_index].covered = true;
      placed.push_back({x, y, radius, base.top + 2 * half.z()});
      break;
    }
  }
  // After the blocks, so that a room's table is the walls' one, block for block.
  if (options.room) {
    add({{0, -1.01, 0.125}, {1.5, 0.01, 0.875}, 0, SurfaceKind::kWall}, 4 * texel, wall);
    add({{1.21, 0, 0.125}, {0.01, 1.5, 0.875}, 0, SurfaceKind::kWall}, 4 * texel, wall);
  }
  return scene;
}

}  // namespace sextant::synth
