#include "sextant/synth/random.h"

#include <cmath>
#include <numbers>

namespace sextant::synth {
namespace {

std::uint64_t Finalise(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

}  // namespace

std::uint64_t HashMix(std::uint64_t a, std::uint64_t b) {
  return Finalise(a + 0x9e3779b97f4a7c15ULL * (Finalise(b) | 1));
}

std::uint64_t Rng::Next() {
  state_ += 0x9e3779b97f4a7c15ULL;
  return Finalise(state_);
}

double Rng::Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }

double Rng::Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }

int Rng::Int(int lo, int hi) {
  const std::uint64_t span = static_cast<std::uint64_t>(hi - lo) + 1;
  return lo + static_cast<int>(Next() % span);  // bias below 2^-32 for the spans used here
}

double Rng::Normal() {
  // Box-Muller with u1 in (0, 1] so that the logarithm is finite.
  const double u1 = 1.0 - Uniform();
  const double u2 = Uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

Eigen::Vector3d RandomVector(Rng& rng, Range x, Range y, Range z) {
  const double vz = rng.Uniform(z.lo, z.hi);
  const double vy = rng.Uniform(y.lo, y.hi);
  const double vx = rng.Uniform(x.lo, x.hi);
  return {vx, vy, vz};
}

}  // namespace sextant::synth
