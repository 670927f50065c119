// Rays in packets of 4 or 8: the renderer's fast path for the pixels that
// see the room's floor, ceiling and walls or one face of a box (most of every
// image). It computes what cast() and apparent_temperature() compute there,
// in float and one lane per pixel; the per-pixel code in sim_scene.cpp stays
// the reference for everything else (cylinders, flames, packets across an
// edge or a silhouette). Both read their constants from sim_scene_internal.h,
// and tests/test_simulator.cpp checks that the two give the same images.
//
// Everything below is a template over the lane type, always inlined into the
// entry points packet_temperatures4() (SSE2) and packet_temperatures8() (compiled
// for AVX2), which do the same operations per lane.

#include <cmath>
#include <cstring>
#include <limits>

#include "datasets/sim/sim_scene.h"
#include "datasets/sim/sim_scene_internal.h"

namespace firebot::sim {
using namespace simd;

namespace {

// Objects grow by this much in packet_may_hit() [m], far above float rounding
// at garage distances (about 2e-6 m at 20 m).
constexpr float kPacketMargin = 0.002f;
// exit_lanes() when the rays do not end on one room face / are not all in the room.
constexpr int kMixedFaces = -1, kOutside = -2;

template <class F>
FIREBOT_LANES F smoothstep_lanes(float e0, float e1, F x) {
  const F t = clamp((x - e0) * (1.0f / (e1 - e0)), 0.0f, 1.0f);
  return t * t * (3.0f - 2.0f * t);
}

template <class F>
FIREBOT_LANES F seam_distance_lanes(F x, float period) {
  const F r = x - period * to_float(floor_int(x * (1.0f / period)));
  return min(r, period - r);
}

template <class F>
FIREBOT_LANES F seam_lanes(F x, float period, float width) {
  return 1.0f - smoothstep_lanes(0.5f * width, width, seam_distance_lanes(x, period));
}

template <class F>
FIREBOT_LANES F noise_lanes(F x, F y, const NoiseKey& key) {
  using I = IntOf<F>;
  using internal::kLatticeBits;
  const I ix = floor_int(x), iy = floor_int(y);
  F tx = x - to_float(ix), ty = y - to_float(iy);
  tx = tx * tx * (3.0f - 2.0f * tx);
  ty = ty * ty * (3.0f - 2.0f * ty);
  const I mask = splat_int<F>(static_cast<std::int32_t>(internal::kLatticeMask));
  const I x0 = (ix + static_cast<std::int32_t>(key.ox)) & mask, y0 = (iy + static_cast<std::int32_t>(key.oy)) & mask;
  const I x1 = (x0 + 1) & mask, y1 = (y0 + 1) & mask;
  const I r0 = y0 << kLatticeBits, r1 = y1 << kLatticeBits;
  const auto scramble = static_cast<std::int32_t>(key.scramble);
  const float* lattice = internal::noise_lattice();
  const F a = gather(lattice, (r0 | x0) ^ scramble), b = gather(lattice, (r0 | x1) ^ scramble);
  const F c = gather(lattice, (r1 | x0) ^ scramble), d = gather(lattice, (r1 | x1) ^ scramble);
  const F top = a + (b - a) * tx, bottom = c + (d - c) * tx;
  return top + (bottom - top) * ty;
}

// internal::rim_rise() where the edge distance is below kRimWidth, else 0.
template <class F>
FIREBOT_LANES F rim_lanes(F edge, F smooth) {
  using namespace internal;
  const F rise = static_cast<float>(kRimRise) +
                 static_cast<float>(kRimShare) * max(splat<F>(0.0f), smooth - static_cast<float>(kRimReference_c));
  return edge < static_cast<float>(kRimWidth) ? rise : splat<F>(0.0f);
}

// The slab test of the rays against a box turned by yaw (cos, sin) about z:
// where they enter (near; axis: the last axis to raise it, as cast_box())
// and leave (far), with origin and directions in the box frame.
template <class F>
struct Slab {
  F near, far;
  IntOf<F> axis;
  float lo[3];
  F ld[3];
  FIREBOT_LANES Slab(const cv::Vec3f& center, const cv::Vec3f& half, float c, float s, const cv::Vec3f& o,
                     const Rays<F>& rays) {
    const cv::Vec3f rel = o - center;
    lo[0] = c * rel[0] + s * rel[1];
    lo[1] = -s * rel[0] + c * rel[1];
    lo[2] = rel[2];
    ld[0] = c * rays.x + s * rays.y;
    ld[1] = -s * rays.x + c * rays.y;
    ld[2] = rays.z;
    near = splat<F>(-std::numeric_limits<float>::max());
    far = splat<F>(std::numeric_limits<float>::max());
    axis = splat_int<F>(-1);
    for (int a = 0; a < 3; ++a) {
      // Never divide by zero: the slab bounds then stay finite and no NaN
      // can turn a hit into a miss.
      const F dir = abs(ld[a]) < 1e-20f ? splat<F>(1e-20f) : ld[a];
      const F t1 = (-half[a] - lo[a]) / dir, t2 = (half[a] - lo[a]) / dir;
      const F enter = min(t1, t2);
      const IntOf<F> take = enter > near;
      near = take ? enter : near;
      axis = take ? splat_int<F>(a) : axis;
      far = min(far, max(t1, t2));
    }
  }
};

}  // namespace

template <class F>
inline F TextureMap::sample_lanes(F u, F v) const {
  using I = IntOf<F>;
  const F x =
      clamp((u - static_cast<float>(u0_)) * static_cast<float>(inv_texel_), 0.0f, static_cast<float>(width_ - 1));
  const F y =
      clamp((v - static_cast<float>(v0_)) * static_cast<float>(inv_texel_), 0.0f, static_cast<float>(height_ - 1));
  const I i = min(truncate(x), splat_int<F>(width_ - 2)), j = min(truncate(y), splat_int<F>(height_ - 2));
  const F fx = x - to_float(i), fy = y - to_float(j);
  const I k = j * width_ + i;
  const float* values = values_.data();
  const F a = gather(values, k), b = gather(values, k + 1);
  const F c = gather(values, k + width_), d = gather(values, k + width_ + 1);
  const F top = a + (b - a) * fx, bottom = c + (d - c) * fx;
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

template <class F>
inline int Scene::exit_lanes(const cv::Vec3f& o, const Rays<F>& rays, F& t) const {
  // As cast_room(): the nearest exit through the planes of the room, the
  // earlier axis winning ties.
  using I = IntOf<F>;
  const F d[3] = {rays.x, rays.y, rays.z};
  const float hi[3] = {static_cast<float>(kLength), static_cast<float>(kWidth), static_cast<float>(kHeight)};
  const float eps = static_cast<float>(internal::kEps);
  F best = splat<F>(std::numeric_limits<float>::infinity());
  I axis = splat_int<F>(-1);
  for (int a = 0; a < 3; ++a) {
    const F t_a = (d[a] > 0.0f ? splat<F>(hi[a] - o[a]) : splat<F>(-o[a])) / d[a];
    const I take = (abs(d[a]) >= eps) & (t_a > eps) & (t_a < best);
    best = take ? t_a : best;
    axis = take ? splat_int<F>(a) : axis;
  }
  if (any(axis < 0)) return kOutside;
  t = best;
  const F d_axis = axis == 0 ? d[0] : axis == 1 ? d[1] : d[2];
  // Faces 0 floor, 1 ceiling, 2 / 3 walls x = 0 / L, 4 / 5 walls y = 0 / W.
  const I faces = 2 * (axis == 2 ? splat_int<F>(0) : axis + 1) + (d_axis > 0.0f ? splat_int<F>(1) : splat_int<F>(0));
  return all(faces == faces[0]) ? faces[0] : kMixedFaces;
}

// The exact slab test of box i in float: true when every ray enters it
// through one face, at least kPacketMargin inside that face's edges (so
// that the per-pixel test in double agrees), with `hit` on that face.
template <class F>
inline bool Scene::box_lanes(std::size_t i, const cv::Vec3f& o, const Rays<F>& rays, ObjectLanes<F>& hit) const {
  using I = IntOf<F>;
  const Box& b = boxes_[i];
  const cv::Vec3f half(b.half);
  const Slab<F> slab(cv::Vec3f(b.center), half, static_cast<float>(b.cos_yaw), static_cast<float>(b.sin_yaw), o, rays);
  const F near = slab.near, far = slab.far;
  const I axis = slab.axis;
  const float* lo = slab.lo;
  const F* ld = slab.ld;
  if (!all((near <= far) & (near > static_cast<float>(internal::kEps)) & (axis == axis[0]))) return false;
  const int a = axis[0], ua = a == 0 ? 1 : 0, va = a == 2 ? 1 : 2;
  F local[3];
  for (int k = 0; k < 3; ++k) local[k] = lo[k] + near * ld[k];
  const I positive = local[a] > 0.0f;
  if (!all(positive == positive[0])) return false;
  if (!all((abs(local[ua]) <= half[ua] - kPacketMargin) & (abs(local[va]) <= half[va] - kPacketMargin))) return false;
  // Surface coordinates, edge distance and map as cast_box().
  const bool plus = positive[0] != 0;
  hit.t = near;
  hit.u = local[ua] + static_cast<float>(3.1 * a + 17.0 * static_cast<double>(i));
  hit.v = local[va] + (plus ? 0.0f : 5.3f);
  hit.edge = min(half[ua] - abs(local[ua]), half[va] - abs(local[va]));
  hit.material = b.material;
  hit.map = box_maps_[i] < 0 ? -1 : box_maps_[i] + 2 * a + (plus ? 0 : 1);
  return true;
}

// The side of vertical cylinder i: true when every ray enters it there, at
// least kPacketMargin inside its silhouette and its ends.
template <class F>
inline bool Scene::cylinder_lanes(std::size_t i, const cv::Vec3f& o, const Rays<F>& rays, ObjectLanes<F>& hit) const {
  const Cylinder& cy = cylinders_[i];
  const auto r = static_cast<float>(cy.radius), z0 = static_cast<float>(cy.z0), z1 = static_cast<float>(cy.z1);
  const float ox = o[0] - static_cast<float>(cy.cx), oy = o[1] - static_cast<float>(cy.cy);
  const float cq = ox * ox + oy * oy - r * r;
  if (!(cq > 0.0f) || o[2] <= z0 || o[2] >= z1) return false;  // inside, above or below: caps may show
  const F a = rays.x * rays.x + rays.y * rays.y, bq = ox * rays.x + oy * rays.y;
  const F disc = bq * bq - a * cq;
  // Closest approach to the axis at most r - margin: disc >= a (2 r m - m^2).
  if (!all((a > static_cast<float>(internal::kEps)) & (disc >= a * (2.0f * r - kPacketMargin) * kPacketMargin)))
    return false;
  const F t = (-bq - sqrt_lanes(disc)) / a;
  const F z = o[2] + t * rays.z;
  if (!all((t > static_cast<float>(internal::kEps)) & (z >= z0 + kPacketMargin) & (z <= z1 - kPacketMargin)))
    return false;
  // As cast_cylinder()'s side.
  const F px = ox + t * rays.x, py = oy + t * rays.y;
  hit.t = t;
  hit.u = atan2_lanes(py, px) * r + static_cast<float>(40.0 * static_cast<double>(i));
  hit.v = z;
  hit.edge = min(z - z0, z1 - z);
  hit.material = cy.material;
  hit.map = cylinder_maps_[i];  // the side's map; -1 for flames
  return true;
}

template <class F>
inline bool Scene::may_hit_lanes(int id, const cv::Vec3f& o, const Rays<F>& rays, F t) const {
  using I = IntOf<F>;
  const PacketBox& b = packet_boxes_[id >= 0 ? static_cast<std::size_t>(id) : boxes_.size() + (-1 - id)];
  const Slab<F> slab(b.center, b.half, b.cos_yaw, b.sin_yaw, o, rays);
  const I miss = (slab.near > slab.far) | (slab.far <= 0.0f) | (slab.near >= t * 1.0001f);
  return !all(miss);
}

// surface_temperature() of room face `face` at the world points (px, py, pz).
template <class F>
inline F Scene::room_surface_lanes(int face, F px, F py, F pz) const {
  // Surface coordinates as room_face_coordinates().
  F u = px, v = py;
  if (face == 2 || face == 3) {
    u = py + 40.0f * static_cast<float>(face - 2);
    v = pz;
  } else if (face >= 4) {
    u = px + 40.0f * static_cast<float>(face - 4);
    v = pz;
  }
  const float L = static_cast<float>(kLength), W = static_cast<float>(kWidth), H = static_cast<float>(kHeight);
  const F edge = min(min(pz, H - pz), min(px, L - px) + min(py, W - py));

  // The smooth map, then fine_temperature().
  const F smooth = maps_[static_cast<std::size_t>(face)].sample_lanes(u, v);
  // Of fine_temperature() only the rim: the rest of the room faces' detail is in the maps.
  return smooth + rim_lanes(edge, smooth);
}

// apparent_temperature() from the surface temperature T of the hits at t
// (world points px, py, pz): the hot smoke layer along the path inside it,
// then haze.
template <class F>
inline F Scene::atmosphere_lanes(const cv::Vec3f& o, const Rays<F>& rays, F t, F px, F py, F pz, F T,
                                 double t_s) const {
  using I = IntOf<F>;
  using namespace internal;
  const auto smoke_bottom = static_cast<float>(heat_.smoke_bottom_z);
  const I rising = (pz > smoke_bottom) & (rays.z > static_cast<float>(kEps));
  if (any(rising)) {
    const F t_enter = max(splat<F>(0.0f), (smoke_bottom - o[2]) / rays.z);
    const F length = (t - t_enter) * rays.length;
    const I inside = rising & (length > 0.0f);
    if (any(inside)) {
      // As smoke_structure(), at the middle of the path through the layer.
      const F t_middle = 0.5f * (t_enter + t);
      const F mx = o[0] + t_middle * rays.x, my = o[1] + t_middle * rays.y;
      F plumes = splat<F>(0.0f);
      for (int k = 0; k < kSmokeOctaves; ++k) {
        const SmokeOctave& so = kSmokeOctave[k];
        const auto f = static_cast<float>(so.frequency), c = static_cast<float>(so.cos), s = static_cast<float>(so.sin);
        const F u = f * (c * mx - s * my) + static_cast<float>(so.drift_u * t_s);
        const F v = f * (s * mx + c * my) + static_cast<float>(so.drift_v * t_s);
        plumes += static_cast<float>(so.amplitude) * noise_lanes(u, v, smoke_[static_cast<std::size_t>(k)]);
      }
      const F smoke_T = static_cast<float>(heat_.smoke_c) + plume_.sample_lanes(px, py) +
                        static_cast<float>(kSmokeTextureShare * (heat_.smoke_c - 15.0)) * plumes;
      const F absorption = static_cast<float>(heat_.smoke_absorption) * (1.0f + static_cast<float>(kSmokeDensity) * plumes);
      const F opacity = 1.0f - exp_nonpositive(-absorption * length);
      T = inside ? T + (smoke_T - T) * opacity : T;
    }
  }
  if (heat_.haze_per_m > 0) {
    const F a = 1.0f - exp_nonpositive(-static_cast<float>(heat_.haze_per_m) * t * rays.length);
    T = T + (static_cast<float>(heat_.haze_c) - T) * a;
  }
  return T;
}

// surface_temperature() of an object's face (not flames).
template <class F>
inline F Scene::object_surface_lanes(const ObjectLanes<F>& hit) const {
  using namespace internal;
  const F u = hit.u, v = hit.v;
  const F smooth = maps_[static_cast<std::size_t>(hit.map)].sample_lanes(u, v);
  F T = smooth;
  if (hit.material == Material::CarWindow) {
    T += hit.edge < static_cast<float>(kWindowFrame) ? splat<F>(static_cast<float>(kWindowFrameRise)) : splat<F>(0.0f);
  } else if (hit.material == Material::Tyre) {
    const auto cell = static_cast<float>(kTyreCell), ring = static_cast<float>(kTyreRing);
    const F du = u - to_float(floor_int(u * (1.0f / cell))) * cell - ring, dv = v - ring;
    T += static_cast<float>(kTyreRingRise) * seam_lanes(sqrt_lanes(du * du + dv * dv),
                                                        static_cast<float>(kTyreRingPeriod),
                                                        static_cast<float>(kTyreRingWidth));
  } else {
    const SeamSet seams = seams_of(hit.material);
    for (int k = 0; k < seams.count; ++k) {
      const SeamLine& line = seams.line[k];
      T += static_cast<float>(line.amplitude) *
           seam_lanes(line.along_u ? u : v, static_cast<float>(line.period), static_cast<float>(line.width));
    }
  }
  return T + rim_lanes(hit.edge, smooth);
}

template <class F>
inline F Scene::temperature_lanes(const cv::Vec3f& o, const Rays<F>& rays, F t, int face, double t_s) const {
  const F px = o[0] + t * rays.x, py = o[1] + t * rays.y, pz = o[2] + t * rays.z;
  return atmosphere_lanes(o, rays, t, px, py, pz, room_surface_lanes(face, px, py, pz), t_s);
}

template <class F>
inline bool Scene::packet_temperatures_lanes(const cv::Matx33f& R, const cv::Vec3f& C, const float* x_in,
                                             const float* y_in, const float* length, const std::vector<int>& candidates,
                                             double t_s, float* out) const {
  const F x = load<F>(x_in), y = load<F>(y_in);
  const Rays<F> rays{R(0, 0) * x + R(0, 1) * y + R(0, 2), R(1, 0) * x + R(1, 1) * y + R(1, 2),
                     R(2, 0) * x + R(2, 1) * y + R(2, 2), load<F>(length)};
  F t;
  const int face = exit_lanes(C, rays, t);
  if (face == kOutside) return false;
  // The objects that may stand in front of the room.
  constexpr std::size_t kMaxNear = 16;
  int near[kMaxNear];
  std::size_t near_count = 0;
  for (int c : candidates)
    if (may_hit_lanes(c, C, rays, t)) {
      if (near_count == kMaxNear) return false;
      near[near_count++] = c;
    }
  F T;
  if (near_count == 0) {
    if (face == kMixedFaces) return false;
    T = temperature_lanes(C, rays, t, face, t_s);
  } else {
    // One face of one object hit by every ray, nearer than the room in
    // every lane and with nothing else that may be in front of it.
    int chosen = 0;
    bool found = false;
    ObjectLanes<F> hit;
    for (std::size_t k = 0; k < near_count; ++k) {
      ObjectLanes<F> h;
      const int id = near[k];
      const bool whole = id >= 0 ? box_lanes(static_cast<std::size_t>(id), C, rays, h)
                                 : cylinder_lanes(static_cast<std::size_t>(-1 - id), C, rays, h);
      if (whole && all(h.t * 1.0001f < t) && (!found || all(h.t < hit.t))) {
        chosen = id;
        found = true;
        hit = h;
      }
    }
    if (!found || hit.map < 0) return false;  // map < 0: flames
    for (std::size_t k = 0; k < near_count; ++k)
      if (near[k] != chosen && may_hit_lanes(near[k], C, rays, hit.t)) return false;
    const F px = C[0] + hit.t * rays.x, py = C[1] + hit.t * rays.y, pz = C[2] + hit.t * rays.z;
    T = atmosphere_lanes(C, rays, hit.t, px, py, pz, object_surface_lanes(hit), t_s);
  }
  std::memcpy(out, &T, sizeof T);
  return true;
}

bool Scene::packet_temperatures4(const cv::Matx33f& R, const cv::Vec3f& C, const float* x, const float* y,
                                 const float* length, const std::vector<int>& candidates, double t_s,
                                 float* out) const {
  return packet_temperatures_lanes<F4>(R, C, x, y, length, candidates, t_s, out);
}

bool Scene::packet_temperatures8(const cv::Matx33f& R, const cv::Vec3f& C, const float* x, const float* y,
                                 const float* length, const std::vector<int>& candidates, double t_s,
                                 float* out) const {
  return packet_temperatures_lanes<F8>(R, C, x, y, length, candidates, t_s, out);
}

bool Scene::room_packet_exit(const cv::Vec3f& o, const RayPacket& rays, F4& t, int& face) const {
  F4 exit;
  face = exit_lanes(o, rays, exit);
  if (face < 0) return false;
  t = exit;
  return true;
}

bool Scene::packet_may_hit(int id, const cv::Vec3f& o, const RayPacket& rays, F4 t) const {
  return may_hit_lanes(id, o, rays, t);
}

F4 Scene::room_packet_temperature(const cv::Vec3f& o, const RayPacket& rays, F4 t, int face, double t_s) const {
  return temperature_lanes(o, rays, t, face, t_s);
}

}  // namespace firebot::sim
