#pragma once
// Four lanes of float or int32 in one SSE register, with GCC's vector
// extensions: +, -, *, / and comparisons work lane by lane (a comparison
// gives -1 where true, 0 where false) and `mask ? a : b` selects per lane.
// Plain SSE2, so every x86-64 machine runs the same instructions and gets
// the same bits. Used by the simulator's four-ray packets.

#include <cstdint>
#include <cstring>

namespace firebot::sim::simd {

typedef float F4 __attribute__((vector_size(16)));
typedef std::int32_t I4 __attribute__((vector_size(16)));

inline F4 splat(float x) { return F4{x, x, x, x}; }
inline I4 splat_int(std::int32_t x) { return I4{x, x, x, x}; }
inline F4 min(F4 a, F4 b) { return a < b ? a : b; }
inline F4 max(F4 a, F4 b) { return a > b ? a : b; }
inline F4 clamp(F4 x, F4 lo, F4 hi) { return min(max(x, lo), hi); }
inline I4 min_int(I4 a, I4 b) { return a < b ? a : b; }
inline F4 abs(F4 x) { return x < 0.0f ? -x : x; }
inline F4 to_float(I4 i) { return __builtin_convertvector(i, F4); }
inline I4 truncate(F4 x) { return __builtin_convertvector(x, I4); }

// floor() as integers; |x| < 2^31.
inline I4 floor_int(F4 x) {
  const I4 i = truncate(x);
  return i + (x < to_float(i));  // the comparison is -1 where truncation rounded up
}

inline bool any(I4 mask) { return (mask[0] | mask[1] | mask[2] | mask[3]) != 0; }
inline bool all(I4 mask) { return (mask[0] & mask[1] & mask[2] & mask[3]) != 0; }

// Four table reads (SSE2 has no gather).
inline F4 gather(const float* table, I4 index) {
  return F4{table[index[0]], table[index[1]], table[index[2]], table[index[3]]};
}

// exp(x) for x <= 0 to about 2 float ulps (x below -87 gives e^-87; NaN too): 2^n e^r with
// n = round(x / ln 2), |r| <= ln 2 / 2, e^r from its Taylor series to r^6
// (truncation below 2e-7 relative).
inline F4 exp_nonpositive(F4 x) {
  x = min(max(x, splat(-87.0f)), splat(0.0f));  // max() turns NaN into -87
  const F4 n = to_float(floor_int(x * 1.44269504f + 0.5f));
  const F4 r = (x - n * 0.693145752f) - n * 1.42860677e-6f;  // ln 2 in two parts: n * 0.693145752 is exact
  F4 p = 1.0f / 120.0f + r * (1.0f / 720.0f);
  p = 1.0f / 24.0f + r * p;
  p = 1.0f / 6.0f + r * p;
  p = 0.5f + r * p;
  p = 1.0f + r * p;
  p = 1.0f + r * p;
  const I4 bits = (truncate(n) + 127) << 23;  // 2^n, n in [-126, 0]
  F4 scale;
  std::memcpy(&scale, &bits, sizeof scale);
  return p * scale;
}

}  // namespace firebot::sim::simd
