// sextant-sift and the matchers give the same answers on every instruction set: each Highway
// target this build compiled and this CPU runs (SSE4, AVX2, AVX3 on x86; NEON, SVE, SVE2 on
// arm64; EMU128 everywhere) on a rendered desk frame and a real 7-Scenes frame, and, with a
// reference written on another architecture, across architectures (scripts/cross-test writes
// it with the x86 build and compares the arm64 build under several emulated CPUs):
//
//   SEXTANT_SIMD_WRITE=DIR    writes each frame's features (first target) and matches
//   SEXTANT_SIMD_COMPARE=DIR  compares every target's features and this build's matches with
//                             those in DIR
//
// Features must agree within kTolerance (floating point: FMA contraction and vector width
// change the last bits of a blur); matches computed from the same descriptors must be
// identical (the distance is integer arithmetic).
#include <gtest/gtest.h>

#include <hwy/targets.h>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "sextant/features/extractor.h"
#include "sextant/image/gray_decoder.h"
#include "sextant/localize/matcher.h"
#include "sextant/map/map_file.h"
#include "sextant/testing/build_paths.h"
#include "sextant/testing/data.h"

namespace sextant {
namespace {

// How far two targets' (or two machines') features may differ, and still be "the same". Seen on
// 2026-12-24 (docs/arm64.md): targets with FMA (AVX2, AVX3, NEON, SVE, SVE2 at any vector
// length) agree to the bit among themselves; arm64 against AVX3 differs by at most 3.1e-5 px,
// 3.1e-5 deg and one descriptor byte (1 descriptor of 891); x86 targets without FMA (SSE4,
// SSSE3, SCALAR) by 0.0012 px, 0.037 deg and one byte (20 descriptors of 620).
struct Tolerance {
  double unpaired_share = 0.005;  // keypoints of one with no counterpart in the other
  double position_px = 0.01;      // between paired keypoints
  double orientation_deg = 0.1;
  int descriptor_byte = 2;        // largest difference of one descriptor byte
  double differing_share = 0.05;  // paired keypoints whose descriptors differ at all
};
constexpr Tolerance kTolerance;
// On the doubled image (the default map's octave, which `sextant locate` and the map builder
// run) the blurs are four times as large and the last bits spread further. Seen on 2026-12-25
// on the kitchen frame, AVX3 against SSE4 and SSSE3: 0.0027 px, 0.44 deg (one keypoint whose
// orientation peak is nearly flat) and 4 in one byte, 127 descriptors of 2326; the FMA
// targets agree to the bit.
constexpr Tolerance kDoubledTolerance{0.005, 0.01, 1.0, 6, 0.1};

struct Comparison {
  std::size_t keypoints_a = 0, keypoints_b = 0, paired = 0, differing = 0;
  double max_position = 0, max_orientation = 0;
  int max_byte = 0;
  bool Identical() const {
    return keypoints_a == keypoints_b && paired == keypoints_a && differing == 0 &&
           max_position == 0 && max_orientation == 0;
  }
  std::string Row(const std::string& name) const {
    std::ostringstream s;
    s << name << ": " << keypoints_a << " vs " << keypoints_b << " keypoints, " << paired
      << " paired, max |dpos| " << max_position << " px, max |dangle| " << max_orientation
      << " deg, " << differing << " descriptors differ, max |dbyte| " << max_byte
      << (Identical() ? " (bit-identical)" : "");
    return s.str();
  }
};

double AngleDifference(float a, float b) {
  const double d = std::abs(static_cast<double>(a) - b);
  return std::min(d, 360 - d);
}

// Pairs each keypoint of a with the nearest of b of about the same scale (in-order first: when
// the two lists are identical this is exact and quick).
Comparison Compare(const Features& a, const Features& b) {
  Comparison c;
  c.keypoints_a = a.size();
  c.keypoints_b = b.size();
  std::vector<bool> used(b.size(), false);
  for (std::size_t i = 0; i < a.size(); ++i) {
    const Keypoint& p = a.keypoints[i];
    auto close = [&](std::size_t j) {
      const Keypoint& q = b.keypoints[j];
      return !used[j] && std::hypot(p.x - q.x, p.y - q.y) < 0.5 &&
             std::abs(p.scale - q.scale) < 0.02 * p.scale &&
             AngleDifference(p.orientation, q.orientation) < 5;
    };
    std::optional<std::size_t> match;
    if (i < b.size() && close(i)) {
      match = i;
    } else {
      double best = 1e9;
      for (std::size_t j = 0; j < b.size(); ++j) {
        if (!close(j)) continue;
        const double d = std::hypot(p.x - b.keypoints[j].x, p.y - b.keypoints[j].y);
        if (d < best) best = d, match = j;
      }
    }
    if (!match) continue;
    used[*match] = true;
    ++c.paired;
    const Keypoint& q = b.keypoints[*match];
    c.max_position =
        std::max(c.max_position, static_cast<double>(std::hypot(p.x - q.x, p.y - q.y)));
    c.max_orientation = std::max(c.max_orientation, AngleDifference(p.orientation, q.orientation));
    int worst = 0;
    for (int k = 0; k < kDescriptorSize; ++k) {
      worst = std::max(worst, std::abs(int{a.Descriptor(i)[k]} - int{b.Descriptor(*match)[k]}));
    }
    if (worst > 0) ++c.differing;
    c.max_byte = std::max(c.max_byte, worst);
  }
  return c;
}

void ExpectWithinTolerance(const Comparison& c, const std::string& what,
                           const Tolerance& tolerance) {
  const double n = static_cast<double>(std::max(c.keypoints_a, c.keypoints_b));
  EXPECT_GT(c.keypoints_a, 100u) << what;
  EXPECT_LE(n - static_cast<double>(c.paired), tolerance.unpaired_share * n) << c.Row(what);
  EXPECT_LE(c.max_position, tolerance.position_px) << c.Row(what);
  EXPECT_LE(c.max_orientation, tolerance.orientation_deg) << c.Row(what);
  EXPECT_LE(c.max_byte, tolerance.descriptor_byte) << c.Row(what);
  EXPECT_LE(static_cast<double>(c.differing),
            tolerance.differing_share * static_cast<double>(c.paired))
      << c.Row(what);
}

// Features as raw bytes: count, then per keypoint five floats, then the descriptors.
void WriteFeatures(const std::filesystem::path& path, const Features& f) {
  std::ofstream out(path, std::ios::binary);
  const std::uint64_t n = f.size();
  out.write(reinterpret_cast<const char*>(&n), sizeof n);
  out.write(reinterpret_cast<const char*>(f.keypoints.data()),
            static_cast<std::streamsize>(n * sizeof(Keypoint)));
  out.write(reinterpret_cast<const char*>(f.descriptors.data()),
            static_cast<std::streamsize>(f.descriptors.size()));
  ASSERT_TRUE(out.good()) << path;
}

Features ReadFeatures(const std::filesystem::path& path) {
  Features f;
  std::ifstream in(path, std::ios::binary);
  std::uint64_t n = 0;
  in.read(reinterpret_cast<char*>(&n), sizeof n);
  if (!in || n > 1'000'000) {
    ADD_FAILURE() << "cannot read the reference features " << path;
    return f;
  }
  f.keypoints.resize(n);
  f.descriptors.resize(n * kDescriptorSize);
  in.read(reinterpret_cast<char*>(f.keypoints.data()),
          static_cast<std::streamsize>(n * sizeof(Keypoint)));
  in.read(reinterpret_cast<char*>(f.descriptors.data()),
          static_cast<std::streamsize>(f.descriptors.size()));
  if (!in) ADD_FAILURE() << "truncated reference features " << path;
  return f;
}

std::string MatchesText(const std::vector<Match2D3D>& matches) {
  std::ostringstream s;
  s.precision(9);
  for (const Match2D3D& m : matches) s << m.query << ' ' << m.keypoint << ' ' << m.distance << '\n';
  return s.str();
}

std::filesystem::path EnvDir(const char* name) {
  const char* value = std::getenv(name);
  return value != nullptr ? std::filesystem::path(value) : std::filesystem::path();
}

std::string Arch() {
#if defined(__aarch64__)
  return "arm64";
#elif defined(__x86_64__)
  return "amd64";
#else
  return "other";
#endif
}

class SimdTargets : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const auto scene = (testing::BinaryDir() / SEXTANT_TEST_SCENE_FROM_BINARY).lexically_normal();
    map_ = new KeypointMap(ReadMap(scene / "desk.smap"));
  }
  static void TearDownTestSuite() {
    delete map_;
    map_ = nullptr;
  }

  // The features of every target, the first being the one the dispatch picks by itself.
  struct Run {
    std::string target;
    Features features;
  };
  static std::vector<Run> ExtractOnEveryTarget(const cv::Mat& gray,
                                               const ExtractorOptions& options) {
    std::vector<Run> runs;
    std::vector<std::int64_t> targets = hwy::SupportedAndGeneratedTargets();
    // Widest first: the one dispatch picks.
    std::sort(targets.begin(), targets.end());
    for (const std::int64_t target : targets) {
      hwy::SetSupportedTargetsForTest(target);
      Run run{hwy::TargetName(target), {}};
      CreateFeatureExtractor(options)->Extract(gray, &run.features);
      runs.push_back(std::move(run));
    }
    hwy::SetSupportedTargetsForTest(0);
    return runs;
  }

  // Each frame twice: as sextantd extracts it against the map (first octave 0 against the
  // doubled map), the per-frame path, and at the map's own octave (doubled), as `sextant locate`
  // and the map builder do.
  void CheckFrame(const std::string& frame, const cv::Mat& gray) {
    const ExtractorOptions tracker = TrackerExtractorOptions(map_->extractor);
    ExtractorOptions doubled = ExtractorOptionsFromInfo(map_->extractor);
    doubled.sextant_sift.first_octave = -1;
    ASSERT_NE(tracker.sextant_sift.first_octave, -1);
    CheckFrameWith(frame, gray, tracker, kTolerance);
    CheckFrameWith(frame + "-doubled", gray, doubled, kDoubledTolerance);
  }

  void CheckFrameWith(const std::string& name, const cv::Mat& gray,
                      const ExtractorOptions& extractor, const Tolerance& tolerance) {
    ASSERT_FALSE(gray.empty()) << name;
    const std::vector<Run> runs = ExtractOnEveryTarget(gray, extractor);
    ASSERT_FALSE(runs.empty());
    std::cout << name << " on " << Arch() << ", " << runs.size() << " target(s):\n";
    for (std::size_t i = 1; i < runs.size(); ++i) {
      const Comparison c = Compare(runs[0].features, runs[i].features);
      const std::string what = name + " " + runs[0].target + " vs " + runs[i].target;
      std::cout << "  " << c.Row(what) << '\n';
      ExpectWithinTolerance(c, what, tolerance);
    }

    // Matching: the exact and the KD-tree search of the same query descriptors.
    auto match = [&](const Features& query, MatcherIndex index) {
      MatcherOptions options;
      options.index = index;
      DescriptorMatcher matcher(*map_, options);
      std::vector<Match2D3D> matches;
      matcher.Match(query, &matches);
      return matches;
    };

    if (const auto dir = EnvDir("SEXTANT_SIMD_WRITE"); !dir.empty()) {
      std::filesystem::create_directories(dir);
      WriteFeatures(dir / (name + ".features"), runs[0].features);
      testing::WriteText(dir / (name + ".origin"), Arch() + " " + runs[0].target);
      testing::WriteText(dir / (name + ".exact.matches"),
                         MatchesText(match(runs[0].features, MatcherIndex::kExact)));
      testing::WriteText(dir / (name + ".kdtree.matches"),
                         MatchesText(match(runs[0].features, MatcherIndex::kKdTree)));
    }
    if (const auto dir = EnvDir("SEXTANT_SIMD_COMPARE"); !dir.empty()) {
      const Features reference = ReadFeatures(dir / (name + ".features"));
      const std::string origin = testing::ReadFile(dir / (name + ".origin"));
      for (const Run& run : runs) {
        const std::string what = name + " " + Arch() + " " + run.target + " vs " + origin;
        const Comparison c = Compare(reference, run.features);
        std::cout << "  " << c.Row(what) << '\n';
        ExpectWithinTolerance(c, what, tolerance);
      }
      // The other machine's descriptors, matched here: the same matches, to the bit.
      for (const auto& [index, file] : {std::pair{MatcherIndex::kExact, ".exact.matches"},
                                        std::pair{MatcherIndex::kKdTree, ".kdtree.matches"}}) {
        const std::string expected = testing::ReadFile(dir / (name + file));
        const std::string got = MatchesText(match(reference, index));
        EXPECT_FALSE(expected.empty()) << dir / (name + file);
        EXPECT_EQ(got, expected) << name << file << ": " << Arch() << " differs from " << origin;
        std::cout << "  " << name << file << ": " << std::count(got.begin(), got.end(), '\n')
                  << " matches, " << (got == expected ? "identical to " : "DIFFERENT from ")
                  << origin << '\n';
      }
    }
  }

  static KeypointMap* map_;
};
KeypointMap* SimdTargets::map_ = nullptr;

// A frame of the built-in desk video (the daemon tests' scene).
TEST_F(SimdTargets, DeskFrame) {
  const auto scene = (testing::BinaryDir() / SEXTANT_TEST_SCENE_FROM_BINARY).lexically_normal();
  CheckFrame("desk", ReadGrayImage(scene / "desk/video/frames/000030.png"));
}

// A real hand-held frame (7-Scenes red kitchen, SEXTANT_DATA).
TEST_F(SimdTargets, KitchenFrame) {
  const auto data = testing::DataDir();
  ASSERT_FALSE(data.empty());
  CheckFrame("kitchen",
             ReadGrayImage(data / "sevenscenes_redkitchen/frames/frame-000100.color.jpg"));
}

}  // namespace
}  // namespace sextant
