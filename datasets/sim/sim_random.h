#pragma once
// Portable randomness for the simulator.
//
// std::normal_distribution and std::uniform_real_distribution give different
// numbers on different standard libraries, so the simulator never uses them:
// - per-pixel noise comes from a counter-based hash of (seed, frame, camera,
//   pixel), so any thread may render any pixel and the output stays identical;
// - sequential streams (IMU noise, FFC schedule) use std::mt19937_64, whose
//   output is fixed by the standard, with our own uniform and normal samplers.

#include <cmath>
#include <cstdint>
#include <random>

namespace firebot::sim {

// SplitMix64 finaliser: a bijective, well-mixing 64-bit hash.
inline std::uint64_t mix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

inline std::uint64_t hash_key(std::uint64_t a, std::uint64_t b = 0, std::uint64_t c = 0, std::uint64_t d = 0) {
  return mix64(mix64(mix64(mix64(a) ^ b) ^ c) ^ d);
}

// Uniform in [0, 1) from the top 53 bits.
inline double unit_from_hash(std::uint64_t h) { return static_cast<double>(h >> 11) * 0x1.0p-53; }

// Standard normal by Box-Muller from one hash (two 53-bit uniforms).
inline double normal_from_hash(std::uint64_t h) {
  const double u1 = (static_cast<double>(h >> 11) + 1.0) * 0x1.0p-53;  // (0, 1]
  const double u2 = unit_from_hash(mix64(h));
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

// Cheap approximately normal value (mean 0, std 1) for per-pixel temporal
// noise: the sum of four 16-bit uniforms (Irwin-Hall), rescaled. Its tails
// stop at +-3.46 sigma, which a sensor's temporal noise does not mind.
inline float fast_normal_from_hash(std::uint64_t h) {
  const std::uint32_t s = static_cast<std::uint32_t>(h & 0xffff) + static_cast<std::uint32_t>((h >> 16) & 0xffff) +
                          static_cast<std::uint32_t>((h >> 32) & 0xffff) + static_cast<std::uint32_t>(h >> 48);
  // Sum of 4 U(0,1): mean 2, variance 1/3.
  return (static_cast<float>(s) * (1.0f / 65536.0f) - 2.0f) * 1.7320508f;
}

// A sequential random stream with portable samplers.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : engine_(mix64(seed)) {}
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  double normal() { return normal_from_hash(engine_()); }

 private:
  std::mt19937_64 engine_;
};

}  // namespace firebot::sim
