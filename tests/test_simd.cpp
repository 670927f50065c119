// The simulator's lane helpers (datasets/sim/simd.h) against the standard
// library, at 4 and 8 lanes: exp, atan2, floor, sqrt, gather, any/all.

#include <catch2/catch.hpp>
#include <cmath>
#include <limits>

#include "datasets/sim/simd.h"

// 8-lane vectors are passed between this file's own functions, compiled
// for plain x86-64: GCC's note on the AVX calling convention does not apply.
#pragma GCC diagnostic ignored "-Wpsabi"

using namespace firebot::sim::simd;

namespace {

template <class F>
F lanes_from(const float* values) {
  return load<F>(values);
}

template <class F>
void check_helpers() {
  constexpr int n = Lanes<F>::n;
  // exp on [-86, 0]: relative error of a few float ulps (at -87, the
  // smallest normal floats, 1e-5).
  double worst_exp = 0.0;
  for (int i = 0; i + n - 1 <= 86000; i += n) {
    float x[8];
    for (int k = 0; k < n; ++k) x[k] = -0.001f * static_cast<float>(i + k);
    const F e = exp_nonpositive(lanes_from<F>(x));
    for (int k = 0; k < n; ++k)
      worst_exp = std::max(worst_exp, std::abs(e[k] / std::exp(static_cast<double>(x[k])) - 1.0));
  }
  CHECK(worst_exp < 5e-7);
  const F special = exp_nonpositive(F{} + std::numeric_limits<float>::quiet_NaN());
  CHECK(special[0] == Approx(std::exp(-87.0)).epsilon(1e-5));  // NaN gives e^-87
  CHECK(exp_nonpositive(F{})[n - 1] == 1.0f);
  CHECK(exp_nonpositive(F{} - 87.0f)[0] == Approx(std::exp(-87.0)).epsilon(1e-5));
  CHECK(exp_nonpositive(F{} - 1.0f)[0] == Approx(0.36787944).epsilon(3e-7));  // 1 / e
  CHECK(exp_nonpositive(F{} - 1000.0f)[0] == Approx(std::exp(-87.0)).epsilon(1e-5));

  // atan2 all around the circle, at several radii.
  double worst_atan = 0.0;
  for (int i = 0; i < 3600; i += n) {
    float y[8], x[8];
    for (int k = 0; k < n; ++k) {
      const double angle = -M_PI + 2 * M_PI * (i + k + 0.5) / 3600.0, radius = 0.1 + (i + k) % 7;
      y[k] = static_cast<float>(radius * std::sin(angle));
      x[k] = static_cast<float>(radius * std::cos(angle));
    }
    const F a = atan2_lanes(lanes_from<F>(y), lanes_from<F>(x));
    for (int k = 0; k < n; ++k)
      worst_atan = std::max(worst_atan, std::abs(static_cast<double>(a[k]) - std::atan2(double{y[k]}, double{x[k]})));
  }
  CHECK(worst_atan < 5e-7);
  // By hand: the axes and the diagonals.
  const F right = atan2_lanes(F{}, F{} + 1.0f), up = atan2_lanes(F{} + 2.0f, F{});
  const F left = atan2_lanes(F{} + 0.0f, F{} - 3.0f), diagonal = atan2_lanes(F{} - 1.0f, F{} - 1.0f);
  CHECK(right[0] == 0.0f);
  CHECK(up[0] == Approx(M_PI / 2).epsilon(1e-7));
  CHECK(left[0] == Approx(M_PI).epsilon(1e-7));
  CHECK(diagonal[0] == Approx(-3 * M_PI / 4).epsilon(1e-7));

  // floor, truncation towards the integer below, also for negatives.
  float values[8] = {-2.5f, -1.0f, -0.25f, 0.0f, 0.75f, 1.0f, 2.999f, -7.0001f};
  const IntOf<F> floors = floor_int(lanes_from<F>(values));
  for (int k = 0; k < n; ++k) CHECK(floors[k] == static_cast<int>(std::floor(values[k])));
  const F roots = sqrt_lanes(F{} + 2.25f);
  CHECK(roots[n - 1] == 1.5f);

  const float table[4] = {10.0f, 11.0f, 12.0f, 13.0f};
  IntOf<F> index{};
  for (int k = 0; k < n; ++k) index[k] = (3 * k) % 4;
  const F read = gather(table, index);
  for (int k = 0; k < n; ++k) CHECK(read[k] == table[(3 * k) % 4]);
  IntOf<F> mask{};
  CHECK(!any(mask));
  mask[n - 1] = -1;
  CHECK(any(mask));
  CHECK(!all(mask));
  CHECK(all(mask | -1));
}

}  // namespace

TEST_CASE("simd lanes: exp, atan2, floor, sqrt, gather at 4 lanes", "[simd]") { check_helpers<F4>(); }

// GCC lowers 8-lane vectors to pairs of SSE registers outside AVX2 code: the
// same arithmetic, so the same results.
TEST_CASE("simd lanes: the same at 8 lanes", "[simd]") { check_helpers<F8>(); }
