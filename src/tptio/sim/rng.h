#pragma once
// Counter-based random numbers for the simulator. Every random quantity is a pure function of
// (seed, stream, counters), so rendering order and threading cannot change the output, and any
// frame can be rendered on its own (random access) with the same bytes as in a full run.
#include <cmath>
#include <cstdint>

namespace tptio::sim {

/// SplitMix64 finalizer: a bijective 64-bit mixer with good avalanche.
inline std::uint64_t mix64(std::uint64_t z) {
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

/// Hash of a seed and up to three counters.
inline std::uint64_t hash64(std::uint64_t seed, std::uint64_t a, std::uint64_t b = 0,
                            std::uint64_t c = 0) {
  std::uint64_t h = mix64(seed ^ 0x6a09e667f3bcc909ULL);
  h = mix64(h ^ a);
  h = mix64(h ^ (b + 0x3c6ef372fe94f82bULL));
  return mix64(h ^ (c + 0xa54ff53a5f1d36f1ULL));
}

/// Uniform in [0, 1) from the top 53 bits.
inline double uniform01(std::uint64_t h) { return static_cast<double>(h >> 11) * 0x1.0p-53; }

/// Two independent standard normals from one 64-bit hash (Box-Muller on two 32-bit uniforms).
inline void normalPair(std::uint64_t h, float* n0, float* n1) {
  const double u1 = (static_cast<double>(h >> 32) + 0.5) * 0x1.0p-32;  // (0, 1)
  const double u2 = static_cast<double>(h & 0xffffffffULL) * 0x1.0p-32;
  const double r = std::sqrt(-2.0 * std::log(u1));
  const double a = 6.283185307179586 * u2;
  *n0 = static_cast<float>(r * std::cos(a));
  *n1 = static_cast<float>(r * std::sin(a));
}
inline double normal(std::uint64_t h) {
  float a, b;
  normalPair(h, &a, &b);
  return a;
}

/// Named streams so that different uses of one seed never share random numbers.
enum Stream : std::uint64_t {
  kStreamImuGyro = 1,
  kStreamImuAccel = 2,
  kStreamImuBias = 3,
  kStreamTemporalNoise = 10,
  kStreamFpnPixel = 11,
  kStreamFpnColumn = 12,
  kStreamFpnGain = 13,
  kStreamFpnLowFreq = 14,
  kStreamNucSchedule = 20,
  kStreamGainEvents = 21,
  kStreamTexture = 30,
  kStreamVisibleNoise = 40,
};

/// Sequential generator over one stream (for schedules and other serial draws).
class Rng {
 public:
  Rng(std::uint64_t seed, std::uint64_t stream) : seed_(seed), stream_(stream) {}
  std::uint64_t next() { return hash64(seed_, stream_, counter_++); }
  double uniform() { return uniform01(next()); }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  double normal() { return tptio::sim::normal(next()); }

 private:
  std::uint64_t seed_, stream_, counter_ = 0;
};

}  // namespace tptio::sim
