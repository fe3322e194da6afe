// A seeded random generator whose output is fixed by this file alone (SplitMix64 and hand-written
// distributions), so that `sextant synth` writes the same bytes on every machine and standard
// library: std::uniform_real_distribution and friends are implementation-defined.
#pragma once

#include <Eigen/Core>
#include <cstdint>

namespace sextant::synth {

// Mixes two values into one well-spread 64-bit value (SplitMix64's finaliser over a ^ rotated b).
std::uint64_t HashMix(std::uint64_t a, std::uint64_t b);

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : state_(seed) {}
  std::uint64_t Next();                  // SplitMix64
  double Uniform();                      // [0, 1), 53 bits
  double Uniform(double lo, double hi);  // [lo, hi)
  int Int(int lo, int hi);               // [lo, hi], inclusive
  double Normal();                       // standard normal (Box-Muller)
  bool Bernoulli(double p) { return Uniform() < p; }

 private:
  std::uint64_t state_;
};

// A vector of uniform draws in [lo, hi) per axis, drawn z first, then y, then x: one by one,
// because the order of a call's arguments is unspecified (GCC takes them right to left on x86,
// left to right on arm64) and a seed must give the same scene on every machine; z first is the
// order in which the x86 builds made the scenes so far.
struct Range {
  double lo, hi;
};
Eigen::Vector3d RandomVector(Rng& rng, Range x, Range y, Range z);

}  // namespace sextant::synth
