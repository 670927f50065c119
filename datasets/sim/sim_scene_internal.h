#pragma once
// Internals of the scene's thermal textures shared by the per-pixel code
// (sim_scene.cpp) and the ray packets (sim_scene_packets.cpp), so that
// both read one definition of every constant. Not part of the API.

#include <algorithm>
#include <cstdint>

#include "datasets/sim/sim_random.h"
#include "datasets/sim/sim_scene.h"

namespace firebot::sim::internal {

constexpr double kEps = 1e-9;

// The small helpers below are always inlined: with constant arguments their
// divisions fold into multiplications.
[[gnu::always_inline]] inline double smoothstep(double e0, double e1, double x) {
  const double t = std::clamp((x - e0) * (1.0 / (e1 - e0)), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

// floor() as an integer without a libm call (the build targets plain x86-64).
[[gnu::always_inline]] inline std::int64_t floor_int(double x) {
  const auto i = static_cast<std::int64_t>(x);
  return i - static_cast<std::int64_t>(x < static_cast<double>(i));
}

// Distance of `x` to the nearest multiple of `period` (for seams).
[[gnu::always_inline]] inline double seam_distance(double x, double period) {
  const double r = x - period * static_cast<double>(floor_int(x * (1.0 / period)));
  return std::min(r, period - r);
}

// A seam of width w: 1 on the line, 0 away from it (soft edges, no aliasing
// beyond a pixel or two at typical distances).
[[gnu::always_inline]] inline double seam(double x, double period, double width) {
  return 1.0 - smoothstep(0.5 * width, width, seam_distance(x, period));
}

// The smoke layer's plumes (Scene::smoke_structure()): value noise in
// octaves of the horizontal position, each rotated differently and drifting
// with the ceiling jet (0.2-0.5 m/s, faster at finer scales: eddies), read at
// the middle of the ray's path through the layer. The sum is in about
// [-1, 1]: it modulates the smoke's temperature by kSmokeTextureShare of its
// excess over 15 degC and its absorption by kSmokeDensity (rolls of denser,
// hotter smoke between thinner gaps, fig. 5.25).
struct SmokeOctave {
  double frequency;  // [1/m]
  double amplitude;
  double cos, sin;          // rotation of the coordinates
  double drift_u, drift_v;  // [1/s] in the rotated noise coordinates
};
constexpr int kSmokeOctaves = 3;
constexpr SmokeOctave kSmokeOctave[kSmokeOctaves] = {
    {0.35, 0.55, 0.8, 0.6, 0.09, 0.02},  // 2.9 m rolls
    {0.9, 0.30, -0.28, 0.96, 0.2, -0.12},
    {2.2, 0.15, 0.6, -0.8, 0.55, 0.35},
};
constexpr double kSmokeTextureShare = 0.15, kSmokeDensity = 0.6;

// A warmer rim along the edges of every structure (corners exchange heat
// differently), by kRimRise plus kRimShare of the surface's excess over
// kRimReference_c: the heat flux, and with it the difference an edge makes,
// grows with the heating, so heated structure under the smoke shows sharp
// edges and corners. With a constant rim FAST found 246 corners per hot
// frame against the thesis's 844 (first 600 frames, stride 20).
constexpr double kRimWidth = 0.025, kRimRise = 0.6, kRimShare = 0.12, kRimReference_c = 20.0;
[[gnu::always_inline]] inline double rim_rise(double smooth_c) {
  return kRimRise + kRimShare * std::max(0.0, smooth_c - kRimReference_c);
}

// Fine detail of the objects [degC]: most materials have straight seams
// (panel joints, ribs, slats, brackets), T += amplitude * seam(u or v,
// period, width); tyres have rings, car windows warmer frames.
struct SeamLine {
  double amplitude;
  bool along_u;  // seam(u, ...), else seam(v, ...)
  double period, width;
};
struct SeamSet {
  int count;
  SeamLine line[2];
};
constexpr SeamSet seams_of(Material m) {
  switch (m) {
    case Material::Pillar:
      return {1, {{-0.6, false, 1.0, 0.03}, {}}};
    case Material::CarBody:
      return {2, {{-0.8, true, 1.1, 0.02}, {0.6, false, 0.45, 0.03}}};
    case Material::Container:
      return {1, {{0.8, true, 2.0, 0.03}, {}}};
    case Material::Pallet:
      return {1, {{-1.5, true, 0.15, 0.04}, {}}};
    case Material::Scooter:
      return {1, {{1.5, true, 0.5, 0.04}, {}}};
    case Material::Door:  // sections and their panels
      return {2, {{-1.2, false, 0.55, 0.03}, {-0.4, true, 0.6, 0.015}}};
    case Material::Pipe:  // brackets and insulation joints
      return {1, {{-6.0, true, 1.5, 0.05}, {}}};
    case Material::Tray:  // warm cables along the tray, its rungs across
      return {2, {{0.8, false, 0.05, 0.015}, {-0.8, true, 0.3, 0.03}}};
    case Material::Vent:  // the grille's louvres
      return {1, {{-1.5, false, 0.05, 0.012}, {}}};
    default:
      return {0, {}};
  }
}
// The seams of material M (a constant, so that the divisions fold).
template <Material M>
[[gnu::always_inline]] inline double seam_detail(double u, double v) {
  constexpr SeamSet set = seams_of(M);
  double T = 0.0;
  for (int k = 0; k < set.count; ++k)
    T += set.line[k].amplitude * seam(set.line[k].along_u ? u : v, set.line[k].period, set.line[k].width);
  return T;
}
// Tyres: rings of radius kTyreRing around centres every kTyreCell along u.
constexpr double kTyreCell = 0.64, kTyreRing = 0.32, kTyreRingPeriod = 0.18, kTyreRingWidth = 0.03, kTyreRingRise = 1.2;
constexpr double kWindowFrame = 0.06, kWindowFrameRise = 4.0;  // [m], [degC]

// The lattice of value_noise(): 256 x 256 uniform values in [-1, 1] from a
// fixed hash, built once. Reading four corners from it is several times
// cheaper than hashing them.
constexpr int kLatticeBits = 8;
constexpr std::uint32_t kLatticeMask = (1u << kLatticeBits) - 1;
const float* noise_lattice();

// value_noise(), inlined into the texture functions.
[[gnu::always_inline]] inline double noise(double x, double y, const NoiseKey& key) {
  const std::int64_t ix = floor_int(x), iy = floor_int(y);
  double tx = x - static_cast<double>(ix), ty = y - static_cast<double>(iy);
  tx = tx * tx * (3 - 2 * tx);
  ty = ty * ty * (3 - 2 * ty);
  const float* v = noise_lattice();
  const std::uint32_t x0 = (static_cast<std::uint32_t>(ix) + key.ox) & kLatticeMask;
  const std::uint32_t y0 = (static_cast<std::uint32_t>(iy) + key.oy) & kLatticeMask;
  const std::uint32_t x1 = (x0 + 1) & kLatticeMask, y1 = (y0 + 1) & kLatticeMask;
  const std::uint32_t r0 = y0 << kLatticeBits, r1 = y1 << kLatticeBits;
  const double a = v[(r0 | x0) ^ key.scramble], b = v[(r0 | x1) ^ key.scramble];
  const double c = v[(r1 | x0) ^ key.scramble], d = v[(r1 | x1) ^ key.scramble];
  const double top = a + (b - a) * tx, bottom = c + (d - c) * tx;
  return top + (bottom - top) * ty;
}

}  // namespace firebot::sim::internal
