// Four rays at once: the renderer's fast path for the pixels that see the
// room's floor, ceiling and walls (most of every image). It computes what
// cast() and apparent_temperature() compute for a room face, in float and
// four lanes per instruction; the per-pixel code in sim_scene.cpp stays the
// reference for everything else (objects, flames, packets whose rays end on
// different faces). Both read their constants from sim_scene_internal.h, and
// tests/test_simulator.cpp checks that the two give the same images.

#include <cmath>
#include <limits>

#include "datasets/sim/sim_scene.h"
#include "datasets/sim/sim_scene_internal.h"

namespace firebot::sim {
using namespace simd;

namespace {

// Objects grow by this much in packet_may_hit() [m], far above float rounding
// at garage distances (about 2e-6 m at 20 m).
constexpr float kPacketMargin = 0.002f;

F4 smoothstep4(float e0, float e1, F4 x) {
  const F4 t = clamp((x - e0) * (1.0f / (e1 - e0)), splat(0.0f), splat(1.0f));
  return t * t * (3.0f - 2.0f * t);
}

F4 seam_distance4(F4 x, float period) {
  const F4 r = x - period * to_float(floor_int(x * (1.0f / period)));
  return min(r, period - r);
}

F4 seam4(F4 x, float period, float width) { return 1.0f - smoothstep4(0.5f * width, width, seam_distance4(x, period)); }

F4 noise4(F4 x, F4 y, const NoiseKey& key) {
  using internal::kLatticeBits;
  const I4 ix = floor_int(x), iy = floor_int(y);
  F4 tx = x - to_float(ix), ty = y - to_float(iy);
  tx = tx * tx * (3.0f - 2.0f * tx);
  ty = ty * ty * (3.0f - 2.0f * ty);
  const I4 mask = splat_int(static_cast<std::int32_t>(internal::kLatticeMask));
  const I4 x0 = (ix + static_cast<std::int32_t>(key.ox)) & mask, y0 = (iy + static_cast<std::int32_t>(key.oy)) & mask;
  const I4 x1 = (x0 + 1) & mask, y1 = (y0 + 1) & mask;
  const I4 r0 = y0 << kLatticeBits, r1 = y1 << kLatticeBits;
  const auto scramble = static_cast<std::int32_t>(key.scramble);
  const float* lattice = internal::noise_lattice();
  const F4 a = gather(lattice, (r0 | x0) ^ scramble), b = gather(lattice, (r0 | x1) ^ scramble);
  const F4 c = gather(lattice, (r1 | x0) ^ scramble), d = gather(lattice, (r1 | x1) ^ scramble);
  const F4 top = a + (b - a) * tx, bottom = c + (d - c) * tx;
  return top + (bottom - top) * ty;
}

}  // namespace

F4 TextureMap::sample4(F4 u, F4 v) const {
  const F4 x = clamp((u - static_cast<float>(u0_)) * static_cast<float>(inv_texel_), splat(0.0f),
                     splat(static_cast<float>(width_ - 1)));
  const F4 y = clamp((v - static_cast<float>(v0_)) * static_cast<float>(inv_texel_), splat(0.0f),
                     splat(static_cast<float>(height_ - 1)));
  const I4 i = min_int(truncate(x), splat_int(width_ - 2)), j = min_int(truncate(y), splat_int(height_ - 2));
  const F4 fx = x - to_float(i), fy = y - to_float(j);
  const I4 k = j * width_ + i;
  const float* values = values_.data();
  const F4 a = gather(values, k), b = gather(values, k + 1);
  const F4 c = gather(values, k + width_), d = gather(values, k + width_ + 1);
  const F4 top = a + (b - a) * fx, bottom = c + (d - c) * fx;
  return top + (bottom - top) * fy;
}

void Scene::build_packet_boxes() {
  packet_boxes_.clear();
  const cv::Vec3f margin(kPacketMargin, kPacketMargin, kPacketMargin);
  for (const Box& b : boxes_)
    packet_boxes_.push_back({cv::Vec3f(b.center), cv::Vec3f(b.half) + margin, static_cast<float>(b.cos_yaw),
                             static_cast<float>(b.sin_yaw)});
  for (const Cylinder& c : cylinders_) {
    const cv::Vec3d center(c.cx, c.cy, 0.5 * (c.z0 + c.z1)), half(c.radius, c.radius, 0.5 * (c.z1 - c.z0));
    packet_boxes_.push_back({cv::Vec3f(center), cv::Vec3f(half) + margin, 1.0f, 0.0f});
  }
}

bool Scene::room_packet_exit(const cv::Vec3f& o, const RayPacket& rays, F4& t, int& face) const {
  // As cast_room(): the nearest exit through the planes of the room, the
  // earlier axis winning ties.
  const F4 d[3] = {rays.x, rays.y, rays.z};
  const float hi[3] = {static_cast<float>(kLength), static_cast<float>(kWidth), static_cast<float>(kHeight)};
  const float eps = static_cast<float>(internal::kEps);
  F4 best = splat(std::numeric_limits<float>::infinity());
  I4 axis = splat_int(-1);
  for (int a = 0; a < 3; ++a) {
    const F4 t_a = (d[a] > 0.0f ? splat(hi[a] - o[a]) : splat(-o[a])) / d[a];
    const I4 take = (abs(d[a]) >= eps) & (t_a > eps) & (t_a < best);
    best = take ? t_a : best;
    axis = take ? splat_int(a) : axis;
  }
  if (any(axis < 0)) return false;  // outside the room
  const F4 d_axis = axis == 0 ? d[0] : axis == 1 ? d[1] : d[2];
  // Faces 0 floor, 1 ceiling, 2 / 3 walls x = 0 / L, 4 / 5 walls y = 0 / W.
  const I4 faces = 2 * (axis == 2 ? splat_int(0) : axis + 1) + (d_axis > 0.0f ? splat_int(1) : splat_int(0));
  if (!all(faces == faces[0])) return false;
  t = best;
  face = faces[0];
  return true;
}

bool Scene::packet_may_hit(int id, const cv::Vec3f& o, const RayPacket& rays, F4 t) const {
  const PacketBox& b = packet_boxes_[id >= 0 ? static_cast<std::size_t>(id) : boxes_.size() + (-1 - id)];
  const float c = b.cos_yaw, s = b.sin_yaw;
  const cv::Vec3f rel = o - b.center;
  const float lo[3] = {c * rel[0] + s * rel[1], -s * rel[0] + c * rel[1], rel[2]};
  const F4 ld[3] = {c * rays.x + s * rays.y, -s * rays.x + c * rays.y, rays.z};
  F4 near = splat(-std::numeric_limits<float>::max()), far = splat(std::numeric_limits<float>::max());
  for (int a = 0; a < 3; ++a) {
    // Never divide by zero: the slab bounds then stay finite and no NaN can
    // turn a hit into a miss.
    const F4 dir = abs(ld[a]) < 1e-20f ? splat(1e-20f) : ld[a];
    const F4 t1 = (-b.half[a] - lo[a]) / dir, t2 = (b.half[a] - lo[a]) / dir;
    near = max(near, min(t1, t2));
    far = min(far, max(t1, t2));
  }
  const I4 miss = (near > far) | (far <= 0.0f) | (near >= t * 1.0001f);
  return !all(miss);
}

F4 Scene::room_packet_temperature(const cv::Vec3f& o, const RayPacket& rays, F4 t, int face, double t_s) const {
  const F4 px = o[0] + t * rays.x, py = o[1] + t * rays.y, pz = o[2] + t * rays.z;
  // Surface coordinates as room_face_coordinates().
  F4 u = px, v = py;
  if (face == 2 || face == 3) {
    u = py + 40.0f * static_cast<float>(face - 2);
    v = pz;
  } else if (face >= 4) {
    u = px + 40.0f * static_cast<float>(face - 4);
    v = pz;
  }
  const float L = static_cast<float>(kLength), W = static_cast<float>(kWidth), H = static_cast<float>(kHeight);
  const F4 edge = min(min(pz, H - pz), min(px, L - px) + min(py, W - py));

  // surface_temperature(): the smooth map, then fine_temperature().
  F4 T = maps_[static_cast<std::size_t>(face)].sample4(u, v);
  using namespace internal;
  if (face == 0) {
    const auto period = static_cast<float>(kFloorJointPeriod), width = static_cast<float>(kFloorJointWidth);
    T -= static_cast<float>(kFloorJointDepth) * (seam4(u, period, width) + seam4(v, period, width));
  } else if (face >= 2) {
    const auto height = static_cast<float>(kBlockHeight), length = static_cast<float>(kBlockLength);
    const auto mortar = static_cast<float>(kMortarWidth);
    const I4 row = floor_int(v * (1.0f / height));
    const F4 shifted = u + ((row & 1) != 0 ? splat(0.5f * length) : splat(0.0f));
    T -= static_cast<float>(kMortarDepth) * max(seam4(v, height, mortar), seam4(shifted, length, mortar));
    const I4 column = floor_int(shifted * (1.0f / length));
    const std::uint64_t seed = noise_[static_cast<std::size_t>(Material::Wall)].seed;
    F4 offset;
    for (int k = 0; k < 4; ++k) offset[k] = static_cast<float>(block_offset(seed, column[k], row[k]));
    T += offset;
  }
  T += edge < static_cast<float>(kRimWidth) ? splat(static_cast<float>(kRimRise)) : splat(0.0f);

  // apparent_temperature(): the hot smoke layer along the path inside it, then haze.
  const auto smoke_bottom = static_cast<float>(heat_.smoke_bottom_z);
  const I4 rising = (pz > smoke_bottom) & (rays.z > static_cast<float>(kEps));
  if (any(rising)) {
    const F4 t_enter = max(splat(0.0f), (smoke_bottom - o[2]) / rays.z);
    const F4 length = (t - t_enter) * rays.length;
    const I4 inside = rising & (length > 0.0f);
    if (any(inside)) {
      const F4 swirl =
          static_cast<float>(kSwirl) * noise4(px * 0.7f + static_cast<float>(0.3 * t_s), py * 0.7f, swirl_);
      const F4 smoke_T = static_cast<float>(heat_.smoke_c) + plume_.sample4(px, py) + swirl;
      const F4 opacity = 1.0f - exp_nonpositive(-static_cast<float>(heat_.smoke_absorption) * length);
      T = inside ? T + (smoke_T - T) * opacity : T;
    }
  }
  if (heat_.haze_per_m > 0) {
    const F4 a = 1.0f - exp_nonpositive(-static_cast<float>(heat_.haze_per_m) * t * rays.length);
    T = T + (static_cast<float>(heat_.haze_c) - T) * a;
  }
  return T;
}

}  // namespace firebot::sim
