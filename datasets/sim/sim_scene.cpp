#include "datasets/sim/sim_scene.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "datasets/sim/sim_random.h"

namespace firebot::sim {
namespace {

constexpr double kEps = 1e-9;

double smoothstep(double e0, double e1, double x) {
  const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

// Distance of `x` to the nearest multiple of `period` (for seams).
double seam_distance(double x, double period) {
  const double r = x - period * std::floor(x / period);
  return std::min(r, period - r);
}

// A seam of width w: 1 on the line, 0 away from it (soft edges, no aliasing
// beyond a pixel or two at typical distances).
double seam(double x, double period, double width) { return 1.0 - smoothstep(0.5 * width, width, seam_distance(x, period)); }

HeatProfile heat_profile(const SimOptions& o) {
  HeatProfile h{};
  switch (o.heat) {
    case HeatLevel::Cold:
      h = {2.62, 112.0, 1.4, 0.0, 0.0, 1.0, 0.0};
      break;
    case HeatLevel::Warm:
      h = {2.30, 132.0, 1.6, 0.010, 60.0, 1.6, 3.0};
      break;
    case HeatLevel::Hot:
      h = {1.95, 165.0, 1.9, 0.020, 80.0, 2.4, 6.0};
      break;
  }
  if (!o.smoke_haze) h.haze_per_m = 0.0;
  return h;
}

}  // namespace

double value_noise(double x, double y, std::uint64_t seed) {
  const double fx = std::floor(x), fy = std::floor(y);
  const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy);
  double tx = x - fx, ty = y - fy;
  tx = tx * tx * (3 - 2 * tx);
  ty = ty * ty * (3 - 2 * ty);
  // One multiply-xor-shift round per lattice corner is plenty for texture.
  const std::uint64_t base = mix64(seed);
  auto corner = [&](std::int64_t dx, std::int64_t dy) {
    std::uint64_t k = base ^ (static_cast<std::uint64_t>(ix + dx) * 0x9e3779b97f4a7c15ULL) ^
                      (static_cast<std::uint64_t>(iy + dy) * 0xc2b2ae3d27d4eb4fULL);
    k = (k ^ (k >> 31)) * 0xbf58476d1ce4e5b9ULL;
    k ^= k >> 29;
    return static_cast<double>(k >> 11) * 0x1.0p-52 - 1.0;
  };
  const double a = corner(0, 0), b = corner(1, 0), c = corner(0, 1), d = corner(1, 1);
  return (a + (b - a) * tx) + ((c + (d - c) * tx) - (a + (b - a) * tx)) * ty;
}

namespace {
// Multi-scale detail: octaves from 1.6 m down to 12 cm.
double detail(double u, double v, std::uint64_t seed, double amplitude) {
  double sum = 0.0;
  double scale = 1.6, amp = 1.0;
  for (int k = 0; k < 4; ++k) {
    sum += amp * value_noise(u / scale, v / scale, seed + static_cast<std::uint64_t>(k) * 7919);
    scale *= 0.42;  // 1.6, 0.67, 0.28, 0.12 m
    amp *= 0.62;
  }
  return amplitude * sum;
}

// Fine grain below detail(): aggregate, pores, dirt and emissivity specks at
// 9, 4 and 1.8 cm. Real LWIR images show this texture up close (a linear AGC
// stretches it); each octave fades out as the pixel footprint grows from a
// fifth to half of its wavelength, because the detector averages what is finer than
// a pixel (no aliasing into per-pixel noise far away).
double grain(double u, double v, std::uint64_t seed, double amplitude, double footprint) {
  double sum = 0.0;
  double scale = 0.09, amp = 1.0;
  for (int k = 0; k < 3; ++k) {
    const double keep = 1.0 - smoothstep(0.2 * scale, 0.5 * scale, footprint);
    if (keep <= 0.0) break;
    sum += amp * keep * value_noise(u / scale, v / scale, seed + 104729 + static_cast<std::uint64_t>(k) * 7919);
    scale *= 0.45;  // 9, 4, 1.8 cm
    amp *= 0.8;
  }
  return amplitude * sum;
}

}  // namespace

Scene::Scene(const SimOptions& options) : heat_(heat_profile(options)), seed_(options.seed) {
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
    spheres_.push_back({b.center[0], b.center[1], b.center[2], cv::norm(b.half) * 1.001});
  }
  for (const Cylinder& c : cylinders_)
    spheres_.push_back({c.cx, c.cy, 0.5 * (c.z0 + c.z1), std::hypot(c.radius, 0.5 * (c.z1 - c.z0)) * 1.001});
}

void Scene::add_car(const std::string& name, double x, double y, double yaw, bool burning, double warm_c) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  auto at = [&](double along, double across) { return cv::Vec2d(x + c * along - s * across, y + s * along + c * across); };
  const Material body = burning ? Material::Fire : Material::CarBody;
  const Material glass = burning ? Material::Fire : Material::CarWindow;
  const double base = burning ? 240.0 : 14.0 + warm_c;
  const cv::Vec2d b = at(0.0, 0.0);
  boxes_.push_back({name + "_body", body, {b[0], b[1], 0.6}, {2.1, 0.9, 0.35}, yaw, base});
  const cv::Vec2d cabin = at(-0.25, 0.0);
  boxes_.push_back({name + "_cabin", glass, {cabin[0], cabin[1], 1.2}, {1.1, 0.78, 0.25}, yaw, burning ? 260.0 : 10.0});
  for (double along : {-1.35, 1.35})
    for (double across : {-0.84, 0.84}) {
      const cv::Vec2d w = at(along, across);
      boxes_.push_back({name + "_tyre", burning ? Material::Fire : Material::Tyre, {w[0], w[1], 0.32}, {0.32, 0.11, 0.32},
                        yaw, burning ? 180.0 : 17.0 + 0.5 * warm_c});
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
      if (axis == 2) {
        best.material = d[2] < 0 ? Material::Concrete : Material::Ceiling;
        best.base_c = d[2] < 0 ? 13.0 : 16.0;
        best.u = p[0];
        best.v = p[1];
      } else {
        best.material = Material::Wall;
        best.base_c = 15.0;
        best.u = axis == 0 ? p[1] : p[0];
        best.v = p[2];
      }
      best.edge_distance = std::min({p[2], kHeight - p[2], std::min(p[0], kLength - p[0]) + std::min(p[1], kWidth - p[1])});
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
    bool cap = false;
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
          cap = true;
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
    const double px = best.point[0] - cy.cx, py = best.point[1] - cy.cy;
    if (cap) {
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

void Scene::objects_in_cone(const cv::Vec3d& origin, const cv::Vec3d& axis, double half_angle, std::vector<int>& out) const {
  out.clear();
  for (std::size_t k = 0; k < spheres_.size(); ++k) {
    const cv::Vec4d& s = spheres_[k];
    const cv::Vec3d v(s[0] - origin[0], s[1] - origin[1], s[2] - origin[2]);
    const double dist = cv::norm(v);
    bool inside = dist <= s[3];
    if (!inside) {
      const double angle = std::acos(std::clamp(v.dot(axis) / dist, -1.0, 1.0));
      inside = angle <= half_angle + std::asin(std::min(1.0, s[3] / dist));
    }
    if (inside) out.push_back(k < boxes_.size() ? static_cast<int>(k) : -1 - static_cast<int>(k - boxes_.size()));
  }
}

// Amplitudes of grain() [degC] on the floor and on walls, ceiling and pillars;
// tuned so that the keypoint counts match the thesis's real frames (tables 10-12).
constexpr double kFloorGrain = 2.3;
constexpr double kWallGrain = 1.8;

double Scene::surface_temperature(const Hit& h, double t_s) const {
  const cv::Vec3d& p = h.point;
  const std::uint64_t s = seed_ * 1315423911ULL + static_cast<std::uint64_t>(static_cast<int>(h.material)) * 97;
  double T = h.base_c + heat_.ambient_rise_c;
  const double u = h.u, v = h.v;
  switch (h.material) {
    case Material::Fire: {
      // Flames flicker: noise that moves upwards with time.
      const double flicker = value_noise(u * 3.0, v * 3.0 - 2.5 * t_s, s) + 0.5 * value_noise(u * 9.0, v * 9.0 - 6.0 * t_s, s + 1);
      return h.base_c + 45.0 * flicker;
    }
    case Material::Concrete:
      T += detail(u, v, s, 0.55) + grain(u, v, s, kFloorGrain, h.footprint_m);
      // Painted bay lines (lower emissivity) and expansion joints.
      T -= 0.9 * (seam(v - 0.4, 2.8, 0.10) + seam(u, 5.0, 0.10) * (v < 3.2 || v > 11.8 ? 1.0 : 0.0));
      T -= 0.5 * (seam(u, 6.0, 0.02) + seam(v, 6.0, 0.02));
      break;
    case Material::Wall:
      T += detail(u, v, s, 0.45) + grain(u, v, s, kWallGrain, h.footprint_m);
      // Concrete blocks 0.4 x 0.2 m with mortar seams, staggered rows.
      {
        const double row = std::floor(v / 0.2);
        const double shifted = u + (static_cast<long long>(row) % 2 == 0 ? 0.0 : 0.2);
        T -= 0.35 * std::max(seam(v, 0.2, 0.012), seam(shifted, 0.4, 0.012));
        // Each block differs a little (moisture, cure).
        T += 0.25 * (2.0 * unit_from_hash(hash_key(s, static_cast<std::uint64_t>(std::floor(shifted / 0.4) + 1000),
                                                   static_cast<std::uint64_t>(row + 1000))) - 1.0);
      }
      break;
    case Material::Ceiling:
      T += detail(u, v, s, 0.5) + grain(u, v, s, kWallGrain, h.footprint_m) + 0.9 * (1.0 - smoothstep(0.15, 0.3, seam_distance(u, 2.5)));
      break;
    case Material::Pillar:
      T += detail(u, v, s, 0.4) + grain(u, v, s, kWallGrain, h.footprint_m) - 0.6 * seam(v, 1.0, 0.03);
      break;
    case Material::CarBody:
      T += detail(u, v, s, 0.5) - 0.8 * seam(u, 1.1, 0.02) + 0.6 * seam(v, 0.45, 0.03);
      break;
    case Material::CarWindow:
      // Glass reflects the (cold) ceiling: smooth reflections, frames warmer.
      T += 1.2 * value_noise(u * 0.8, v * 2.0, s) + (h.edge_distance < 0.06 ? 4.0 : 0.0);
      break;
    case Material::Tyre:
      T += detail(u, v, s, 0.4) + 1.2 * seam(std::hypot(u - std::floor(u / 0.64) * 0.64 - 0.32, v - 0.32), 0.18, 0.03);
      break;
    case Material::Container:
      // Corrugated steel: ribs every 0.3 m.
      T += detail(u, v, s, 0.5) + 0.7 * std::sin(2 * M_PI * u / 0.3) + 0.8 * seam(u, 2.0, 0.03);
      break;
    case Material::Pallet:
      T += detail(u, v, s, 0.5) - 1.5 * seam(u, 0.15, 0.04);
      break;
    case Material::Scooter:
      T += detail(u, v, s, 0.7) + 1.5 * seam(u, 0.5, 0.04);
      break;
    case Material::Door:
      T += detail(u, v, s, 0.4) - 1.2 * seam(v, 0.55, 0.03) - 0.4 * seam(u, 0.6, 0.015);
      break;
    case Material::Pipe:
      T += detail(u, v, s, 1.5) - 6.0 * seam(u, 1.5, 0.05);  // brackets and insulation joints
      break;
  }
  // Edges of structures: a thin warmer rim (corners exchange heat differently).
  if (h.edge_distance < 0.025) T += 0.6;
  // Heating by the fires: hotter around them, with texture, scaled by the heat level.
  double heating = 0.0;
  for (const FireSource& f : fires_) {
    const cv::Vec3d dv = p - f.position;
    heating += f.power * 22.0 / (1.0 + dv.dot(dv) / 2.0);
  }
  // Heated structure under the smoke layer.
  const double smoke_heat = (heat_.smoke_c - 15.0) * 0.22 * smoothstep(heat_.smoke_bottom_z - 0.8, kHeight, p[2]);
  const double texture = 0.7 + 0.6 * value_noise(u / 0.25, v / 0.25, s + 99);
  T += heat_.fire_heating * heating * texture + smoke_heat * texture;
  return T;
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
      double plume = 0.0;
      for (const FireSource& f : fires_) {
        const double dx = h.point[0] - f.position[0], dy = h.point[1] - f.position[1];
        plume += f.power * 70.0 * std::exp(-(dx * dx + dy * dy) / 18.0);
      }
      const double swirl = 8.0 * value_noise(h.point[0] * 0.7 + 0.3 * t_s, h.point[1] * 0.7, seed_ + 5);
      const double smoke_T = heat_.smoke_c + plume + swirl;
      const double opacity = 1.0 - std::exp(-heat_.smoke_absorption * length);
      T = T + (smoke_T - T) * opacity;
    }
  }
  if (heat_.haze_per_m > 0) {
    const double a = 1.0 - std::exp(-heat_.haze_per_m * h.depth * dir_len);
    T = T + (heat_.haze_c - T) * a;
  }
  return T;
}

Json Scene::to_json() const {
  Json objects = Json::array();
  for (const Box& b : boxes_)
    objects.push_back({{"name", b.name}, {"shape", "box"}, {"center", {b.center[0], b.center[1], b.center[2]}},
                       {"half_extents", {b.half[0], b.half[1], b.half[2]}}, {"yaw_rad", b.yaw},
                       {"base_temperature_c", b.base_c}, {"fire", b.material == Material::Fire}});
  for (const Cylinder& c : cylinders_)
    objects.push_back({{"name", c.name}, {"shape", "vertical_cylinder"}, {"center_xy", {c.cx, c.cy}},
                       {"radius", c.radius}, {"z_range", {c.z0, c.z1}}, {"base_temperature_c", c.base_c},
                       {"fire", c.material == Material::Fire}});
  return Json{{"room", {{"length_x_m", kLength}, {"width_y_m", kWidth}, {"height_z_m", kHeight}}},
              {"objects", objects},
              {"smoke_layer", {{"bottom_z_m", heat_.smoke_bottom_z}, {"temperature_c", heat_.smoke_c},
                               {"absorption_per_m", heat_.smoke_absorption}}},
              {"haze_per_m", heat_.haze_per_m}};
}

}  // namespace firebot::sim
