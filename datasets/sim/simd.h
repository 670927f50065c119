#pragma once
// Lanes of float or int32 with GCC's vector extensions: +, -, *, / and
// comparisons work lane by lane (a comparison gives -1 where true, 0 where
// false) and `mask ? a : b` selects per lane. F4 / I4 are one SSE register
// (every x86-64 machine), F8 / I8 one AVX register. Everything here is
// always inlined and written once for both widths, so that code inlined into
// a function compiled for AVX2 (`[[gnu::target("avx2")]]`) uses AVX2, and
// each lane does exactly the same operations at either width (no FMA): the
// same bits on every machine. Used by the simulator's ray packets.

#include <cstdint>
#include <cstring>

// The 8-lane helpers are always inlined: the ABI of passing AVX vectors
// without AVX never applies (CMakeLists.txt silences GCC's -Wpsabi for the
// file that instantiates them; includers that do not are unaffected).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"

namespace firebot::sim::simd {

typedef float F4 __attribute__((vector_size(16)));
typedef std::int32_t I4 __attribute__((vector_size(16)));
typedef float F8 __attribute__((vector_size(32)));
typedef std::int32_t I8 __attribute__((vector_size(32)));

template <class F, class I, int N>
struct LaneTypes {
  using Float = F;
  using Int = I;
  static constexpr int n = N;
};
template <class V>
struct Lanes;  // by float or int vector
template <>
struct Lanes<F4> : LaneTypes<F4, I4, 4> {};
template <>
struct Lanes<I4> : LaneTypes<F4, I4, 4> {};
template <>
struct Lanes<F8> : LaneTypes<F8, I8, 8> {};
template <>
struct Lanes<I8> : LaneTypes<F8, I8, 8> {};
template <class V>
using IntOf = typename Lanes<V>::Int;
template <class V>
using FloatOf = typename Lanes<V>::Float;

#define FIREBOT_LANES [[gnu::always_inline]] inline

template <class V>
FIREBOT_LANES V splat(float x) {
  return V{} + x;
}
template <class V>
FIREBOT_LANES IntOf<V> splat_int(std::int32_t x) {
  return IntOf<V>{} + x;
}
template <class V>
FIREBOT_LANES V min(V a, V b) {
  return a < b ? a : b;
}
template <class V>
FIREBOT_LANES V max(V a, V b) {
  return a > b ? a : b;
}
template <class F>
FIREBOT_LANES F clamp(F x, float lo, float hi) {
  return min(max(x, splat<F>(lo)), splat<F>(hi));
}
template <class F>
FIREBOT_LANES F abs(F x) {
  return x < 0.0f ? -x : x;
}
template <class I>
FIREBOT_LANES FloatOf<I> to_float(I i) {
  return __builtin_convertvector(i, FloatOf<I>);
}
template <class F>
FIREBOT_LANES IntOf<F> truncate(F x) {
  return __builtin_convertvector(x, IntOf<F>);
}

// floor() as integers; |x| < 2^31.
template <class F>
FIREBOT_LANES IntOf<F> floor_int(F x) {
  const IntOf<F> i = truncate(x);
  return i + (x < to_float(i));  // the comparison is -1 where truncation rounded up
}

template <class I>
FIREBOT_LANES bool any(I mask) {
  std::int32_t r = 0;
  for (int k = 0; k < Lanes<I>::n; ++k) r |= mask[k];
  return r != 0;
}
template <class I>
FIREBOT_LANES bool all(I mask) {
  std::int32_t r = -1;
  for (int k = 0; k < Lanes<I>::n; ++k) r &= mask[k];
  return r != 0;
}

// One table read per lane.
template <class I>
FIREBOT_LANES FloatOf<I> gather(const float* table, I index) {
  FloatOf<I> r;
  for (int k = 0; k < Lanes<I>::n; ++k) r[k] = table[index[k]];
  return r;
}

template <class F>
FIREBOT_LANES F sqrt_lanes(F x) {
  for (int k = 0; k < Lanes<F>::n; ++k) x[k] = __builtin_sqrtf(x[k]);  // becomes one sqrtps
  return x;
}

// atan2(y, x) to about 1e-7 rad (not both zero): atan on [0, 1] by the
// polynomial of Abramowitz & Stegun 4.4.49 (error <= 2e-8), then the octant.
template <class F>
FIREBOT_LANES F atan2_lanes(F y, F x) {
  const F ax = abs(x), ay = abs(y);
  const IntOf<F> steep = ay > ax;
  const F q = (steep ? ax : ay) / (steep ? ay : ax), q2 = q * q;
  F p = 0.0218612288f + q2 * -0.0040540580f;
  p = -0.0559098861f + q2 * p;
  p = 0.0964200441f + q2 * p;
  p = -0.1390853351f + q2 * p;
  p = 0.1994653599f + q2 * p;
  p = -0.3332985605f + q2 * p;
  p = 0.9999993329f + q2 * p;
  F a = q * p;
  a = steep ? 1.57079633f - a : a;
  a = x < 0.0f ? 3.14159265f - a : a;
  return y < 0.0f ? -a : a;
}

template <class F>
FIREBOT_LANES F load(const float* p) {
  F v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

// exp(x) for x <= 0 to about 2 float ulps (below -87 and NaN give e^-87):
// 2^n e^r with n = round(x / ln 2), |r| <= ln 2 / 2, e^r from its Taylor
// series to r^6 (truncation below 2e-7 relative).
template <class F>
FIREBOT_LANES F exp_nonpositive(F x) {
  x = min(max(x, splat<F>(-87.0f)), splat<F>(0.0f));  // max() turns NaN into -87
  const F n = to_float(floor_int(x * 1.44269504f + 0.5f));
  const F r = (x - n * 0.693145752f) - n * 1.42860677e-6f;  // ln 2 in two parts: n * 0.693145752 is exact
  F p = 1.0f / 120.0f + r * (1.0f / 720.0f);
  p = 1.0f / 24.0f + r * p;
  p = 1.0f / 6.0f + r * p;
  p = 0.5f + r * p;
  p = 1.0f + r * p;
  p = 1.0f + r * p;
  const IntOf<F> bits = (truncate(n) + 127) << 23;  // 2^n, n in [-126, 0]
  F scale;
  std::memcpy(&scale, &bits, sizeof scale);
  return p * scale;
}

}  // namespace firebot::sim::simd

#pragma GCC diagnostic pop
