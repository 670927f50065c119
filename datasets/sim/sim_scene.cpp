#include "datasets/sim/sim_scene.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "datasets/sim/sim_parallel.h"
#include "datasets/sim/sim_random.h"
#include "datasets/sim/sim_scene_internal.h"

namespace firebot::sim {
using namespace internal;

const float* internal::noise_lattice() {
  static const std::vector<float> values = [] {
    std::vector<float> v(std::size_t{1} << (2 * kLatticeBits));
    for (std::size_t i = 0; i < v.size(); ++i)
      v[i] = static_cast<float>(2.0 * unit_from_hash(hash_key(0x1a77, i)) - 1.0);
    return v;
  }();
  return values.data();
}

namespace {

// ---- Realism: the values below set what the thermal images look like. ----
// They were tuned with scripts/sim_realism.sh until OpenCV's SIFT, ORB, FAST
// and GFTT at the thesis settings find about as many keypoints on the AGC'd
// garage-cold/-warm/-hot images as the thesis reports for TSC 1-3 (tables
// 10-12), keeping each value physically plausible (sim_options.h has the
// sensor's part and the measured table).
//
// Heat levels {smoke bottom [m], smoke [degC], LWIR absorption [1/m], haze
// [1/m], haze [degC], fire heating, ambient rise [degC], plume}: the smoke
// layer is largely transparent in the LWIR band (0.25-0.3 per metre: the
// camera sees the ceiling through it, which is why thermal cameras are used
// in smoke) at 55 / 70 / 75 degC and deepens with the heat; the plume above
// the fires exceeds the AGC's I_max (40000 counts, about 121 degC) there, and
// more of it in the hot run, so the masked ceiling grows (table 7). Most of
// each image then lies between 20500 and 33000 counts with the floor near
// 21000 and a few percent above 40000, as in the thesis's histogram (sec.
// 5.1, fig. 5.1). An opaque layer (absorption 1.4-1.9 per metre) at 112-165
// degC painted the upper half of every image above 40000 instead: the AGC
// range then always reached the cap and the contrast of the rest halved.
HeatProfile heat_profile(const SimOptions& o) {
  HeatProfile h{};
  switch (o.heat) {
    case HeatLevel::Cold:
      h = {2.62, 55.0, 0.25, 0.0, 0.0, 1.0, 0.0, 1.0};
      break;
    case HeatLevel::Warm:
      h = {2.30, 70.0, 0.30, 0.010, 40.0, 1.6, 3.0, 1.0};
      break;
    case HeatLevel::Hot:
      h = {1.95, 75.0, 0.30, 0.010, 50.0, 2.4, 6.0, 1.3};
      break;
  }
  if (!o.smoke_haze) h.haze_per_m = 0.0;
  return h;
}

// Temperature rise of the smoke above a fire of power 1 [degC]; it falls off
// with the horizontal distance as exp(-r^2 / kPlumeSpread) [m^2].
constexpr double kPlumeRise = 70.0, kPlumeSpread = 18.0;
// Structure under the smoke layer is heated by it: at the ceiling by half of
// the smoke's excess over 15 degC, fading out 1.5 m below the layer. Heated
// structure, like the surroundings of the fires, shows strong and smooth
// texture (uneven convection and thermal mass): the rise is multiplied by
// 0.7 + n, n a value noise in [-1, 1] on a 0.25 m lattice. The thesis finds
// the features of its fire data there, at the ceiling and around the fires
// (sec. 5.4). The scale sets the counts: 0.2 m gave 1.4-1.9 times the
// thesis's SIFT and FAST, 0.3 m too few FAST corners.
constexpr double kSmokeHeating = 0.5, kHeatedDepth = 1.5;
constexpr double kHeatTextureDepth = 1.0, kHeatTextureScale = 0.25;
// Away from the heat the surfaces are nearly isothermal: the multi-scale
// detail is faint (0.3 of the amplitudes listed per material, i.e. 0.1-0.5
// degC) and so is the 9 cm grain of walls, ceiling and pillars [degC]. The
// floor has no grain: the thesis's histogram has its narrow peak there.
// Stronger fine texture gave two to four times the thesis's SIFT counts.
constexpr double kDetailContrast = 0.3;
constexpr double kWallGrain = 0.36;

// Surface coordinates of a point on a room face; opposite walls are offset
// so that their textures differ.
void room_face_coordinates(int face, const cv::Vec3d& p, double& u, double& v) {
  switch (face) {
    case 0:
    case 1:
      u = p[0];
      v = p[1];
      break;
    case 2:
    case 3:
      u = p[1] + 40.0 * (face - 2);
      v = p[2];
      break;
    default:
      u = p[0] + 40.0 * (face - 4);
      v = p[2];
      break;
  }
}

cv::Vec3d room_face_point(int face, double u, double v) {
  switch (face) {
    case 0:
      return {u, v, 0.0};
    case 1:
      return {u, v, Scene::kHeight};
    case 2:
      return {0.0, u, v};
    case 3:
      return {Scene::kLength, u - 40.0, v};
    case 4:
      return {u, 0.0, v};
    default:
      return {u - 40.0, Scene::kWidth, v};
  }
}

double room_face_base_c(int face) { return face == 0 ? 13.0 : face == 1 ? 16.0 : 15.0; }

}  // namespace

NoiseKey::NoiseKey(std::uint64_t seed) {
  const std::uint64_t h = mix64(seed);
  ox = static_cast<std::uint32_t>(h) & kLatticeMask;
  oy = static_cast<std::uint32_t>(h >> 8) & kLatticeMask;
  scramble = static_cast<std::uint32_t>(h >> 16) & ((1u << (2 * kLatticeBits)) - 1);
}

double value_noise(double x, double y, const NoiseKey& key) { return noise(x, y, key); }

double value_noise(double x, double y, std::uint64_t seed) { return value_noise(x, y, NoiseKey(seed)); }

TextureMap::TextureMap(double u0, double v0, double u1, double v1, double texel)
    : u0_(u0),
      v0_(v0),
      texel_(texel),
      inv_texel_(1.0 / texel),
      width_(std::max(2, static_cast<int>(std::ceil((u1 - u0) / texel)) + 1)),
      height_(std::max(2, static_cast<int>(std::ceil((v1 - v0) / texel)) + 1)),
      values_(static_cast<std::size_t>(width_) * height_, 0.0f) {}

namespace {

// Multi-scale detail: octaves from 1.6 m down to 12 cm.
double detail(double u, double v, const std::array<NoiseKey, 4>& keys, double amplitude) {
  double sum = 0.0;
  double scale = 1.6, amp = 1.0;
  for (const NoiseKey& key : keys) {
    sum += amp * noise(u / scale, v / scale, key);
    scale *= 0.42;  // 1.6, 0.67, 0.28, 0.12 m
    amp *= 0.62;
  }
  return kDetailContrast * amplitude * sum;
}

// Fine grain of concrete (aggregate, pores, dirt) on walls, ceiling and
// pillars: one octave at 9 cm, kept in the texture maps (2.5 cm texels). It
// would alias only where a pixel's footprint exceeds half its wavelength,
// beyond 18 m, and is faint.
double grain(double u, double v, const NoiseKey& key) { return kWallGrain * noise(u / 0.09, v / 0.09, key); }

constexpr double kMapTexel = 0.025;  // texture maps [m]
constexpr double kPlumeTexel = 0.1;  // the plume map [m]

}  // namespace

Scene::Scene(const SimOptions& options) : heat_(heat_profile(options)), seed_(options.seed), threads_(options.threads) {
  // Pillars at the corners of the central bay.
  for (auto [x, y] : {std::pair{6.5, 2.3}, {13.5, 2.3}, {6.5, 13.0}, {13.5, 12.8}})
    cylinders_.push_back({"pillar", Material::Pillar, x, y, 0.25, 0.0, kHeight, 15.5});
  add_car("car_center", 11.0, 7.6, 0.0, false, 4.0);
  add_car("car_burning", 17.6, 2.0, 0.1, true, 0.0);
  add_car("car_northwest", 4.0, 12.6, 0.0, false, 0.0);
  add_car("car_south", 10.5, 1.3, M_PI, false, 8.0);
  boxes_.push_back({"container", Material::Container, {17.0, 13.6, 1.3}, {3.0, 1.2, 1.3}, 0.0, 17.0});
  // Pallet stack: three pallets with boxes on top.
  for (int k = 0; k < 3; ++k)
    boxes_.push_back({"pallet", Material::Pallet, {18.6, 8.0, 0.075 + 0.15 * k}, {0.6, 0.5, 0.075}, 0.05, 16.0});
  boxes_.push_back({"pallet_load", Material::Container, {18.6, 8.0, 0.75}, {0.55, 0.45, 0.3}, 0.05, 15.0});
  boxes_.push_back({"scooter", Material::Scooter, {9.0, 13.9, 0.55}, {0.75, 0.22, 0.3}, 0.0, 19.0});
  boxes_.push_back({"scooter_wheel_front", Material::Tyre, {9.7, 13.9, 0.22}, {0.22, 0.06, 0.22}, 0.0, 17.0});
  boxes_.push_back({"scooter_wheel_rear", Material::Tyre, {8.3, 13.9, 0.22}, {0.22, 0.06, 0.22}, 0.0, 17.0});
  boxes_.push_back({"garage_door", Material::Door, {0.03, 7.5, 1.3}, {0.03, 2.0, 1.3}, 0.0, 12.0});
  boxes_.push_back({"pipe_north", Material::Pipe, {10.0, 14.85, 2.6}, {9.9, 0.07, 0.07}, 0.0, 42.0});
  boxes_.push_back({"pipe_south", Material::Pipe, {10.0, 0.15, 2.75}, {9.9, 0.05, 0.05}, 0.0, 36.0});
  boxes_.push_back({"pipe_east", Material::Pipe, {19.85, 7.5, 2.5}, {0.06, 7.4, 0.06}, 0.0, 39.0});
  // Two burning barrels near the south-west corner, with flames above them.
  for (auto [x, y] : {std::pair{3.0, 2.2}, {3.8, 1.5}}) {
    cylinders_.push_back({"barrel", Material::Fire, x, y, 0.3, 0.0, 0.9, 230.0});
    cylinders_.push_back({"barrel_flame", Material::Fire, x, y, 0.2, 0.9, 1.5, 300.0});
    fires_.push_back({{x, y, 1.0}, 1.0});
  }
  fires_.push_back({{17.6, 2.0, 1.2}, 1.8});  // the burning car
  for (Box& b : boxes_) {
    b.cos_yaw = std::cos(b.yaw);
    b.sin_yaw = std::sin(b.yaw);
  }
  for (std::size_t m = 0; m < noise_.size(); ++m) {
    MaterialNoise& n = noise_[m];
    n.seed = hash_key(seed_, 0x5ce7e, m);
    for (std::size_t k = 0; k < n.detail.size(); ++k) n.detail[k] = NoiseKey(hash_key(n.seed, 1, k));
    n.grain = NoiseKey(hash_key(n.seed, 2));
    n.heat = NoiseKey(hash_key(n.seed, 3));
    n.extra0 = NoiseKey(hash_key(n.seed, 4));
    n.extra1 = NoiseKey(hash_key(n.seed, 5));
  }
  swirl_ = NoiseKey(hash_key(seed_, 0x5a1));
  build_maps();
  build_packet_boxes();
}

void Scene::add_car(const std::string& name, double x, double y, double yaw, bool burning, double warm_c) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  auto at = [&](double along, double across) {
    return cv::Vec2d(x + c * along - s * across, y + s * along + c * across);
  };
  // The burning car burns inside: flames fill the cabin, the body and tyres
  // are steel and rubber heated by them (the thesis's "colder hood").
  const Material glass = burning ? Material::Fire : Material::CarWindow;
  const double base = burning ? 60.0 : 14.0 + warm_c;
  const cv::Vec2d b = at(0.0, 0.0);
  boxes_.push_back({name + "_body", Material::CarBody, {b[0], b[1], 0.6}, {2.1, 0.9, 0.35}, yaw, base});
  const cv::Vec2d cabin = at(-0.25, 0.0);
  boxes_.push_back({name + "_cabin", glass, {cabin[0], cabin[1], 1.2}, {1.1, 0.78, 0.25}, yaw, burning ? 260.0 : 10.0});
  for (double along : {-1.35, 1.35})
    for (double across : {-0.84, 0.84}) {
      const cv::Vec2d w = at(along, across);
      boxes_.push_back({name + "_tyre",
                        Material::Tyre,
                        {w[0], w[1], 0.32},
                        {0.32, 0.11, 0.32},
                        yaw,
                        burning ? 45.0 : 17.0 + 0.5 * warm_c});
    }
}

Hit Scene::cast_room(const cv::Vec3d& o, const cv::Vec3d& d) const {
  Hit best;
  double best_t = std::numeric_limits<double>::infinity();
  // Room interior: the exit through floor, ceiling or a wall.
  {
    const double hi[3] = {kLength, kWidth, kHeight};
    int axis = -1;
    for (int a = 0; a < 3; ++a) {
      if (std::abs(d[a]) < kEps) continue;
      const double t = d[a] > 0 ? (hi[a] - o[a]) / d[a] : -o[a] / d[a];
      if (t > kEps && t < best_t) {
        best_t = t;
        axis = a;
      }
    }
    if (axis >= 0) {
      best.valid = true;
      best.depth = best_t;
      best.point = o + best_t * d;
      best.object = -1;
      const cv::Vec3d& p = best.point;
      best.face = 2 * (axis == 2 ? 0 : axis + 1) + (d[axis] > 0 ? 1 : 0);
      room_face_coordinates(best.face, p, best.u, best.v);
      best.material = best.face == 0 ? Material::Concrete : best.face == 1 ? Material::Ceiling : Material::Wall;
      best.base_c = room_face_base_c(best.face);
      best.edge_distance =
          std::min({p[2], kHeight - p[2], std::min(p[0], kLength - p[0]) + std::min(p[1], kWidth - p[1])});
    }
  }
  if (!best.valid) best.depth = std::numeric_limits<double>::infinity();  // outside the room: objects only
  return best;
}

void Scene::cast_box(std::size_t i, const cv::Vec3d& o, const cv::Vec3d& d, Hit& best) const {
  const Box& b = boxes_[i];
  const double c = b.cos_yaw, s = b.sin_yaw;
  const cv::Vec3d rel = o - b.center;
  // Into the box frame (rotate by -yaw).
  const cv::Vec3d lo(c * rel[0] + s * rel[1], -s * rel[0] + c * rel[1], rel[2]);
  const cv::Vec3d ld(c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]);
  double t_near = -std::numeric_limits<double>::infinity(), t_far = std::numeric_limits<double>::infinity();
  int near_axis = -1;
  bool miss = false;
  for (int a = 0; a < 3 && !miss; ++a) {
    if (std::abs(ld[a]) < kEps) {
      if (std::abs(lo[a]) > b.half[a]) miss = true;
      continue;
    }
    double t1 = (-b.half[a] - lo[a]) / ld[a], t2 = (b.half[a] - lo[a]) / ld[a];
    if (t1 > t2) std::swap(t1, t2);
    if (t1 > t_near) {
      t_near = t1;
      near_axis = a;
    }
    t_far = std::min(t_far, t2);
    if (t_near > t_far) miss = true;
  }
  if (miss || near_axis < 0 || t_near <= kEps || t_near >= best.depth) return;
  best.valid = true;
  best.depth = t_near;
  best.point = o + t_near * d;
  best.material = b.material;
  best.base_c = b.base_c;
  best.object = static_cast<int>(i);
  const cv::Vec3d lp = lo + t_near * ld;
  best.face = box_maps_[i] < 0 ? -1 : box_maps_[i] + 2 * near_axis + (lp[near_axis] > 0 ? 0 : 1);
  // Surface coordinates: the two in-face axes; shifted so faces differ.
  const int ua = near_axis == 0 ? 1 : 0, va = near_axis == 2 ? 1 : 2;
  best.u = lp[ua] + 3.1 * near_axis + 17.0 * static_cast<double>(i);
  best.v = lp[va] + (lp[near_axis] > 0 ? 0.0 : 5.3);
  best.edge_distance = std::min(b.half[ua] - std::abs(lp[ua]), b.half[va] - std::abs(lp[va]));
}

void Scene::cast_cylinder(std::size_t i, const cv::Vec3d& o, const cv::Vec3d& d, Hit& best) const {
  const Cylinder& cy = cylinders_[i];
  const double ox = o[0] - cy.cx, oy = o[1] - cy.cy;
  const double a = d[0] * d[0] + d[1] * d[1];
  double t_hit = std::numeric_limits<double>::infinity();
  int part = 0;  // 0 side, 1 top cap, 2 bottom cap
  if (a > kEps) {
    const double bq = ox * d[0] + oy * d[1];
    const double cq = ox * ox + oy * oy - cy.radius * cy.radius;
    const double disc = bq * bq - a * cq;
    if (disc >= 0) {
      const double t = (-bq - std::sqrt(disc)) / a;
      const double z = o[2] + t * d[2];
      if (t > kEps && z >= cy.z0 && z <= cy.z1) t_hit = t;
    }
  }
  if (std::abs(d[2]) > kEps) {  // top cap (seen from above) and bottom cap (from below)
    for (double zc : {cy.z1, cy.z0}) {
      const double t = (zc - o[2]) / d[2];
      const double px = ox + t * d[0], py = oy + t * d[1];
      if (t > kEps && t < t_hit && px * px + py * py <= cy.radius * cy.radius) {
        t_hit = t;
        part = zc == cy.z1 ? 1 : 2;
      }
    }
  }
  if (t_hit >= best.depth) return;
  best.valid = true;
  best.depth = t_hit;
  best.point = o + t_hit * d;
  best.material = cy.material;
  best.base_c = cy.base_c;
  best.object = -2 - static_cast<int>(i);
  best.face = cylinder_maps_[i] < 0 ? -1 : cylinder_maps_[i] + part;
  const double px = best.point[0] - cy.cx, py = best.point[1] - cy.cy;
  if (part != 0) {
    best.u = px + 40.0 * static_cast<double>(i);
    best.v = py;
    best.edge_distance = cy.radius - std::hypot(px, py);
  } else {
    best.u = std::atan2(py, px) * cy.radius + 40.0 * static_cast<double>(i);
    best.v = best.point[2];
    best.edge_distance = std::min(best.point[2] - cy.z0, cy.z1 - best.point[2]);
  }
}

Hit Scene::cast(const cv::Vec3d& o, const cv::Vec3d& d) const {
  Hit best = cast_room(o, d);
  for (std::size_t i = 0; i < boxes_.size(); ++i) cast_box(i, o, d, best);
  for (std::size_t i = 0; i < cylinders_.size(); ++i) cast_cylinder(i, o, d, best);
  return best;
}

Hit Scene::cast(const cv::Vec3d& o, const cv::Vec3d& d, const std::vector<int>& candidates) const {
  Hit best = cast_room(o, d);
  for (int c : candidates) {
    if (c >= 0)
      cast_box(static_cast<std::size_t>(c), o, d, best);
    else
      cast_cylinder(static_cast<std::size_t>(-1 - c), o, d, best);
  }
  return best;
}

void Scene::project_objects(const cv::Matx33d& R_wc, const cv::Vec3d& C, std::vector<Projection>& out) const {
  const cv::Matx33d R_cw = R_wc.t();
  out.clear();
  // A ray (x, y, 1) reaches camera depth z at t = z, so no hit is nearer than
  // the nearest surface; parts of a body nearer than kNearDepth are clipped
  // away (the vehicle never comes that close to an object).
  constexpr double kNearDepth = 0.05;
  // The projection of the clipped convex body lies inside the bounds of its
  // projected corners and of the points where its edges cross the near plane.
  auto add = [&](int id, const std::array<cv::Vec3d, 8>& corners) {
    std::array<cv::Vec3d, 8> p;
    for (std::size_t k = 0; k < 8; ++k) p[k] = R_cw * (corners[k] - C);
    double b[4] = {std::numeric_limits<double>::max(), std::numeric_limits<double>::lowest(),
                   std::numeric_limits<double>::max(), std::numeric_limits<double>::lowest()};
    auto include = [&](const cv::Vec3d& q) {
      b[0] = std::min(b[0], q[0] / q[2]);
      b[1] = std::max(b[1], q[0] / q[2]);
      b[2] = std::min(b[2], q[1] / q[2]);
      b[3] = std::max(b[3], q[1] / q[2]);
    };
    for (std::size_t k = 0; k < 8; ++k) {
      if (p[k][2] >= kNearDepth) include(p[k]);
      for (std::size_t bit : {1u, 2u, 4u}) {  // the edges from corner k to corners with one more bit set
        const std::size_t j = k | bit;
        if (j == k || (p[k][2] >= kNearDepth) == (p[j][2] >= kNearDepth)) continue;
        const double a = (kNearDepth - p[k][2]) / (p[j][2] - p[k][2]);
        cv::Vec3d q = p[k] + a * (p[j] - p[k]);
        q[2] = kNearDepth;
        include(q);
      }
    }
    if (b[0] > b[1]) return;  // entirely behind the near plane
    // Widened by a relative 1e-6 so that rounding to float stays outside.
    const double margin = 1e-6 * (1.0 + std::max({std::abs(b[0]), std::abs(b[1]), std::abs(b[2]), std::abs(b[3])}));
    out.push_back({cv::Vec4f(static_cast<float>(b[0] - margin), static_cast<float>(b[1] + margin),
                             static_cast<float>(b[2] - margin), static_cast<float>(b[3] + margin)),
                   id});
  };
  std::array<cv::Vec3d, 8> corners;
  for (std::size_t i = 0; i < boxes_.size(); ++i) {
    const Box& box = boxes_[i];
    // Long boxes (pipes) in pieces of at most 2 m: their projection is a thin
    // slanted band that one bounding rectangle would cover badly.
    const int long_axis = box.half[0] >= box.half[1] ? 0 : 1;
    const int pieces = std::max(1, static_cast<int>(std::ceil(box.half[long_axis] / 1.0)));
    for (int piece = 0; piece < pieces; ++piece) {
      cv::Vec3d lo = -box.half, hi = box.half;
      lo[long_axis] = -box.half[long_axis] + 2.0 * box.half[long_axis] * piece / pieces;
      hi[long_axis] = -box.half[long_axis] + 2.0 * box.half[long_axis] * (piece + 1) / pieces;
      for (int k = 0; k < 8; ++k) {
        const double x = k & 1 ? hi[0] : lo[0], y = k & 2 ? hi[1] : lo[1], z = k & 4 ? hi[2] : lo[2];
        corners[static_cast<std::size_t>(k)] =
            box.center + cv::Vec3d(box.cos_yaw * x - box.sin_yaw * y, box.sin_yaw * x + box.cos_yaw * y, z);
      }
      add(static_cast<int>(i), corners);
    }
  }
  for (std::size_t i = 0; i < cylinders_.size(); ++i) {
    const Cylinder& c = cylinders_[i];
    for (int k = 0; k < 8; ++k)
      corners[static_cast<std::size_t>(k)] = {c.cx + (k & 1 ? 1 : -1) * c.radius, c.cy + (k & 2 ? 1 : -1) * c.radius,
                                              k & 4 ? c.z1 : c.z0};
    add(-1 - static_cast<int>(i), corners);
  }
}

void Scene::build_maps() {
  // Fills a map of surface coordinates [u0, u1] x [v0, v1] with the smooth
  // temperature of the surface point `point(u, v)`.
  auto add_map = [&](Material m, double base_c, double u0, double v0, double u1, double v1, const auto& point) {
    TextureMap map(u0, v0, u1, v1, kMapTexel);
    // Rows on all threads for the large maps (the room faces take most of the set-up time).
    parallel_for(map.height(), map.height() >= 64 ? threads_ : 1, [&](int j) {
      for (int i = 0; i < map.width(); ++i) {
        const double u = map.u_at(i), v = map.v_at(j);
        map.at(i, j) = static_cast<float>(smooth_temperature(m, point(u, v), u, v, base_c));
      }
    });
    maps_.push_back(std::move(map));
  };
  // The room faces first: map index = face (room_face_coordinates()).
  for (int face = 0; face < 6; ++face) {
    const double length = face < 2 || face >= 4 ? kLength : kWidth, height = face < 2 ? kWidth : kHeight;
    const double offset = face < 2 ? 0.0 : 40.0 * (face % 2);
    const Material m = face == 0 ? Material::Concrete : face == 1 ? Material::Ceiling : Material::Wall;
    add_map(m, room_face_base_c(face), offset, 0.0, offset + length, height,
            [face](double u, double v) { return room_face_point(face, u, v); });
  }
  // Boxes: six faces each, in the order of cast_box(): axis a, then + and - side.
  for (std::size_t i = 0; i < boxes_.size(); ++i) {
    const Box& b = boxes_[i];
    box_maps_.push_back(b.material == Material::Fire ? -1 : static_cast<int>(maps_.size()));
    if (b.material == Material::Fire) continue;
    for (int a = 0; a < 3; ++a)
      for (int side : {1, -1}) {
        const int ua = a == 0 ? 1 : 0, va = a == 2 ? 1 : 2;
        const double du = 3.1 * a + 17.0 * static_cast<double>(i), dv = side > 0 ? 0.0 : 5.3;
        add_map(b.material, b.base_c, du - b.half[ua], dv - b.half[va], du + b.half[ua], dv + b.half[va],
                [&](double u, double v) {
                  cv::Vec3d lp;
                  lp[a] = side * b.half[a];
                  lp[ua] = u - du;
                  lp[va] = v - dv;
                  return b.center +
                         cv::Vec3d(b.cos_yaw * lp[0] - b.sin_yaw * lp[1], b.sin_yaw * lp[0] + b.cos_yaw * lp[1], lp[2]);
                });
      }
  }
  // Cylinders: side, top cap, bottom cap (cast_cylinder()).
  for (std::size_t i = 0; i < cylinders_.size(); ++i) {
    const Cylinder& c = cylinders_[i];
    cylinder_maps_.push_back(c.material == Material::Fire ? -1 : static_cast<int>(maps_.size()));
    if (c.material == Material::Fire) continue;
    const double du = 40.0 * static_cast<double>(i);
    add_map(c.material, c.base_c, du - M_PI * c.radius, c.z0, du + M_PI * c.radius, c.z1, [&](double u, double v) {
      const double angle = (u - du) / c.radius;
      return cv::Vec3d(c.cx + c.radius * std::cos(angle), c.cy + c.radius * std::sin(angle), v);
    });
    for (double z : {c.z1, c.z0})
      add_map(c.material, c.base_c, du - c.radius, -c.radius, du + c.radius, c.radius,
              [&](double u, double v) { return cv::Vec3d(c.cx + u - du, c.cy + v, z); });
  }
  plume_ = TextureMap(0.0, 0.0, kLength, kWidth, kPlumeTexel);
  for (int j = 0; j < plume_.height(); ++j)
    for (int i = 0; i < plume_.width(); ++i) {
      double rise = 0.0;
      for (const FireSource& f : fires_) {
        const double dx = plume_.u_at(i) - f.position[0], dy = plume_.v_at(j) - f.position[1];
        rise += heat_.plume_scale * f.power * kPlumeRise * std::exp(-(dx * dx + dy * dy) / kPlumeSpread);
      }
      plume_.at(i, j) = static_cast<float>(rise);
    }
}

double Scene::fire_heating(const cv::Vec3d& p) const {
  double heating = 0.0;
  for (const FireSource& f : fires_) {
    const cv::Vec3d dv = p - f.position;
    heating += f.power * 22.0 / (1.0 + dv.dot(dv) / 2.0);
  }
  return heat_.fire_heating * heating;
}

double Scene::smooth_temperature(Material m, const cv::Vec3d& p, double u, double v, double base_c) const {
  const MaterialNoise& n = noise_[static_cast<std::size_t>(m)];
  double T = base_c + heat_.ambient_rise_c;
  switch (m) {
    case Material::Fire:
      break;  // see surface_temperature()
    case Material::Concrete:
      T += detail(u, v, n.detail, 0.55);
      // Painted bay lines (lower emissivity).
      T -= 0.9 * (seam(v - 0.4, 2.8, 0.10) + seam(u, 5.0, 0.10) * (v < 3.2 || v > 11.8 ? 1.0 : 0.0));
      break;
    case Material::Wall:
      T += detail(u, v, n.detail, 0.45) + grain(u, v, n.grain);
      break;
    case Material::Ceiling:
      T += detail(u, v, n.detail, 0.5) + grain(u, v, n.grain) +
           0.9 * (1.0 - smoothstep(0.15, 0.3, seam_distance(u, 2.5)));
      break;
    case Material::Pillar:
      T += detail(u, v, n.detail, 0.4) + grain(u, v, n.grain);
      break;
    case Material::CarBody:
      T += detail(u, v, n.detail, 0.5);
      break;
    case Material::CarWindow:
      // Glass reflects the (cold) ceiling: smooth reflections.
      T += 1.2 * noise(u * 0.8, v * 2.0, n.extra0);
      break;
    case Material::Tyre:
      T += detail(u, v, n.detail, 0.4);
      break;
    case Material::Container:
      // Corrugated steel: ribs every 0.3 m.
      T += detail(u, v, n.detail, 0.5) + 0.7 * std::sin(2 * M_PI * u / 0.3);
      break;
    case Material::Pallet:
      T += detail(u, v, n.detail, 0.5);
      break;
    case Material::Scooter:
      T += detail(u, v, n.detail, 0.7);
      break;
    case Material::Door:
      T += detail(u, v, n.detail, 0.4);
      break;
    case Material::Pipe:
      T += detail(u, v, n.detail, 1.5);
      break;
  }
  // Heating by the fires and by the smoke above, with the texture of heated structure.
  const double smoke_heat =
      (heat_.smoke_c - 15.0) * kSmokeHeating * smoothstep(heat_.smoke_bottom_z - kHeatedDepth, kHeight, p[2]);
  const double texture = 0.7 + kHeatTextureDepth * noise(u / kHeatTextureScale, v / kHeatTextureScale, n.heat);
  return T + (fire_heating(p) + smoke_heat) * texture;
}

double Scene::fine_temperature(const Hit& h) const {
  const MaterialNoise& n = noise_[static_cast<std::size_t>(h.material)];
  const double u = h.u, v = h.v;
  double T = 0.0;
  switch (h.material) {
    case Material::Fire:
      return 0.0;
    case Material::Concrete:
      T -= kFloorJointDepth *
           (seam(u, kFloorJointPeriod, kFloorJointWidth) + seam(v, kFloorJointPeriod, kFloorJointWidth));
      break;
    case Material::Wall: {
      // Concrete blocks 0.4 x 0.2 m with mortar seams, staggered rows; each
      // block differs a little (moisture, cure).
      const std::int64_t row = floor_int(v / kBlockHeight);
      const double shifted = u + (row % 2 == 0 ? 0.0 : 0.5 * kBlockLength);
      T -= kMortarDepth * std::max(seam(v, kBlockHeight, kMortarWidth), seam(shifted, kBlockLength, kMortarWidth));
      T += block_offset(n.seed, floor_int(shifted / kBlockLength), row);
      break;
    }
    case Material::Ceiling:
      break;
    case Material::Pillar:
      T = seam_detail<Material::Pillar>(u, v);
      break;
    case Material::CarBody:
      T = seam_detail<Material::CarBody>(u, v);
      break;
    case Material::CarWindow:
      T += h.edge_distance < kWindowFrame ? kWindowFrameRise : 0.0;
      break;
    case Material::Tyre:
      T += kTyreRingRise * seam(std::hypot(u - std::floor(u / kTyreCell) * kTyreCell - kTyreRing, v - kTyreRing),
                                kTyreRingPeriod, kTyreRingWidth);
      break;
    case Material::Container:
      T = seam_detail<Material::Container>(u, v);
      break;
    case Material::Pallet:
      T = seam_detail<Material::Pallet>(u, v);
      break;
    case Material::Scooter:
      T = seam_detail<Material::Scooter>(u, v);
      break;
    case Material::Door:
      T = seam_detail<Material::Door>(u, v);
      break;
    case Material::Pipe:
      T = seam_detail<Material::Pipe>(u, v);
      break;
  }
  // Edges of structures: a thin warmer rim (corners exchange heat differently).
  if (h.edge_distance < kRimWidth) T += kRimRise;
  return T;
}

double Scene::surface_temperature(const Hit& h, double t_s) const {
  if (h.material == Material::Fire) {
    // Flames flicker: noise that moves upwards with time.
    const MaterialNoise& n = noise_[static_cast<std::size_t>(Material::Fire)];
    const double flicker = value_noise(h.u * 3.0, h.v * 3.0 - 2.5 * t_s, n.extra0) +
                           0.5 * value_noise(h.u * 9.0, h.v * 9.0 - 6.0 * t_s, n.extra1);
    return h.base_c + 45.0 * flicker;
  }
  const double smooth = h.face >= 0 ? maps_[static_cast<std::size_t>(h.face)].sample(h.u, h.v)
                                    : smooth_temperature(h.material, h.point, h.u, h.v, h.base_c);
  return smooth + fine_temperature(h);
}

double Scene::apparent_temperature(const cv::Vec3d& o, const cv::Vec3d& d, const Hit& h, double t_s) const {
  double T = surface_temperature(h, t_s);
  const double dir_len = cv::norm(d);
  // Hot smoke layer: path length inside it, with a temperature that rises
  // towards the fires (the ceiling right above the fire is hottest, sec. 5.1).
  if (h.point[2] > heat_.smoke_bottom_z && d[2] > kEps) {
    const double t_enter = std::max(0.0, (heat_.smoke_bottom_z - o[2]) / d[2]);
    const double length = (h.depth - t_enter) * dir_len;
    if (length > 0) {
      const double swirl = kSwirl * noise(h.point[0] * 0.7 + 0.3 * t_s, h.point[1] * 0.7, swirl_);
      const double smoke_T = heat_.smoke_c + plume_.sample(h.point[0], h.point[1]) + swirl;
      const double opacity = 1.0 - std::exp(static_cast<float>(-heat_.smoke_absorption * length));
      T = T + (smoke_T - T) * opacity;
    }
  }
  if (heat_.haze_per_m > 0) {
    const double a = 1.0 - std::exp(static_cast<float>(-heat_.haze_per_m * h.depth * dir_len));
    T = T + (heat_.haze_c - T) * a;
  }
  return T;
}

Json Scene::to_json() const {
  Json objects = Json::array();
  for (const Box& b : boxes_)
    objects.push_back({{"name", b.name},
                       {"shape", "box"},
                       {"center", {b.center[0], b.center[1], b.center[2]}},
                       {"half_extents", {b.half[0], b.half[1], b.half[2]}},
                       {"yaw_rad", b.yaw},
                       {"base_temperature_c", b.base_c},
                       {"fire", b.material == Material::Fire}});
  for (const Cylinder& c : cylinders_)
    objects.push_back({{"name", c.name},
                       {"shape", "vertical_cylinder"},
                       {"center_xy", {c.cx, c.cy}},
                       {"radius", c.radius},
                       {"z_range", {c.z0, c.z1}},
                       {"base_temperature_c", c.base_c},
                       {"fire", c.material == Material::Fire}});
  return Json{{"room", {{"length_x_m", kLength}, {"width_y_m", kWidth}, {"height_z_m", kHeight}}},
              {"objects", objects},
              {"smoke_layer",
               {{"bottom_z_m", heat_.smoke_bottom_z},
                {"temperature_c", heat_.smoke_c},
                {"absorption_per_m", heat_.smoke_absorption}}},
              {"haze_per_m", heat_.haze_per_m}};
}

}  // namespace firebot::sim
