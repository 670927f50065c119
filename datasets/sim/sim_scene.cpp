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
// The benchmark's rates (`firebot bench --config configs/thesis.json
// --stride 20`, the 20 classical rows, first 600 frames of each drive) did
// not follow: with these surfaces and main's sensor effects recall is
// 0.94-0.99 (thesis 0.76-0.91; GFTT-SURF 0.35-0.41 against 0.06-0.09),
// match rates of the blob pipelines are within 0.05 for SIFT, SURF,
// SURF-BRIEF, SURF-ORB warm and hot, those of the corner pipelines 0.1-0.57
// above the thesis's (ORB-FREAK 0.69-0.75 against 0.17-0.19). Between two
// runs, without and with main's sensor effects and with different texture
// and heat settings, the rates moved by at most about 0.02 while SIFT's
// counts moved by half: what sets them is still open (how alike the two
// cameras' images are, and what makes real matches fail).
//
// Heat levels {smoke bottom [m], smoke [degC], LWIR absorption [1/m], haze
// [1/m], haze [degC], fire heating, ambient rise [degC], plume}, as TSC 1-3
// (sec. 5.1, fig. 5.25): the cold run was recorded minutes after ignition,
// with a thin warm layer at the ceiling that hardly veils it (0.08 per
// metre at 32 degC) and a weak plume; the warm and hot runs have a deep hot
// layer (55 / 75 degC, 0.25-0.3 per metre: largely transparent in the LWIR
// band, the camera sees the ceiling through it, which is why thermal
// cameras are used in smoke) whose plume above the fires exceeds the AGC's
// I_max (40000 counts, about 121 degC), over a larger area in the hot run,
// so that the masked ceiling grows (table 7). The layer before had 55 / 70 /
// 75 degC at 2.62 / 2.30 / 1.95 m in all three runs: the AGC then saturated
// 15-17 % of every image (mostly the heated ceiling; 13.0 % on the hot drive
// of main with the sensor effects) and garage-cold looked like garage-hot.
// Now 9.1 / 13.9 / 13.1 % of the AGC'd pixels are 255 cold / warm / hot
// (whole drives, every 20th left frame; `firebot agc` previews): the
// brightness correction (eq. 11) lifts the heated ceiling of the warm run to
// 255 as much as the larger, brighter hot areas of the hot run, whose mean
// brightness is higher.
HeatProfile heat_profile(const SimOptions& o) {
  HeatProfile h{};
  switch (o.heat) {
    case HeatLevel::Cold:
      h = {2.70, 38.0, 0.08, 0.0, 0.0, 1.0, 0.0, 0.7};
      break;
    case HeatLevel::Warm:
      h = {2.30, 55.0, 0.25, 0.010, 35.0, 1.6, 2.5, 1.0};
      break;
    case HeatLevel::Hot:
      h = {1.90, 75.0, 0.30, 0.010, 50.0, 2.4, 6.0, 1.4};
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
// 0.7 + kHeatTextureDepth * n, n fractal noise of six octaves from a 1 m
// lattice to 3 cm (std about 0.4; one octave's power peaks at twice its
// lattice spacing, so this spans 2 m to 6 cm, the same f^-3 spectrum as the
// surfaces). The thesis finds the features of its fire data there, at the
// ceiling and around the fires (sec. 5.4). Three octaves from 0.5 m (no
// texture below 25 cm) made a band that stood out of the spectrum. The gain
// per octave is the strongest knob of the counts: 0.5 (the f^-4 of
// conduction-smoothed heat) gives the counts in sim_options.h; 0.65 (with
// the surface texture at 0.45 instead of 0.6) gave SIFT 2061 / 1470 / 1047
// and FAST 3205 / 1452 / 569 cold / warm / hot on the whole drives: FAST's
// hot count within the thesis's +-35 %, everything else 1.6-3.6 times it.
constexpr double kSmokeHeating = 0.5, kHeatedDepth = 1.5;
constexpr double kHeatTextureDepth = 0.8, kHeatTextureLattice = 1.0, kHeatTextureGain = 0.5;
constexpr int kHeatTextureOctaves = 6;
// Surface texture: fractal_noise() on lattices from kDetailLattice (3.2 m)
// down to 5 cm (two texels of the maps; its features are 10 cm across),
// times the material's amplitude [degC of the first octave]. Away from the
// heat the surfaces are nearly isothermal: the fine octaves are a tenth of
// a degree. The floor is smoothest: the thesis's histogram has its narrow
// peak there.
constexpr double kDetailLattice = 3.2;
constexpr int kDetailOctaves = 7;
double detail_amplitude_base(Material m) {
  switch (m) {
    case Material::Concrete:
      return 0.25;
    case Material::Wall:
      return 0.45;
    case Material::Ceiling:
      return 0.45;
    case Material::Pillar:
      return 0.35;
    case Material::CarBody:
      return 0.15;
    case Material::Tyre:
      return 0.15;
    case Material::Container:
    case Material::Pallet:
    case Material::Door:
      return 0.2;
    case Material::Scooter:
      return 0.25;
    case Material::Pipe:
      return 0.5;
    case Material::Tray:
    case Material::Light:
    case Material::Vent:
    case Material::Sign:
      return 0.15;
    case Material::CarWindow:
    case Material::Fire:
      return 0.0;
  }
  return 0.0;
}
double detail_amplitude(Material m) {
  // 0.6 of the values below: at them (measured on the first 600 frames,
  // stride 20, with the sensor effects) SIFT found 1632 / 1116 / 739
  // keypoints cold / warm / hot, 1.5-2.8 times the thesis's.
  return 0.6 * detail_amplitude_base(m);
}

// How strongly a surface follows the heating by the fires and the smoke:
// thin steel (trays, light housings, signs, pipes, the container's sheet)
// has little thermal mass and heats faster than the concrete around it;
// wood and rubber conduct poorly. This gives the heated structure under the
// smoke its contrast (the corners the thesis finds at the ceiling, sec.
// 5.4): with one response for all, FAST found 388 corners per hot frame
// against the thesis's 844.
double heating_response(Material m) {
  switch (m) {
    case Material::Tray:
    case Material::Sign:
      return 1.5;
    case Material::Light:
    case Material::Pipe:
    case Material::Container:
      return 1.3;
    case Material::CarBody:
    case Material::Door:
    case Material::Vent:
    case Material::Scooter:
      return 1.2;
    case Material::Pallet:
      return 0.8;
    case Material::Tyre:
      return 0.9;
    default:
      return 1.0;
  }
}

// Irregular joints (formwork panels, saw cuts, beams): lines near k * period
// + jitter_k, jitter_k uniform in +-spread (from a hash of k), so that no
// two gaps are alike and nothing repeats. Returns the distance to the
// nearest line; `index` gets the index of the gap that x lies in.
double jittered_line_distance(double x, double period, double spread, std::uint64_t seed, std::int64_t* index) {
  auto line = [&](std::int64_t k) {
    return period * static_cast<double>(k) + spread * (2.0 * unit_from_hash(hash_key(seed, static_cast<std::uint64_t>(k + (1 << 20)))) - 1.0);
  };
  const std::int64_t k0 = floor_int(x / period);
  double best = std::numeric_limits<double>::infinity();
  std::int64_t gap = k0;
  for (std::int64_t k = k0 - 1; k <= k0 + 2; ++k) {
    const double at = line(k);
    best = std::min(best, std::abs(x - at));
    if (x >= at) gap = k;
  }
  if (index) *index = gap;
  return best;
}
// A joint line's profile: 1 on it, 0 beyond `width` (soft, as seam()).
double joint(double distance, double width) { return 1.0 - smoothstep(0.5 * width, width, distance); }

// Poured walls: formwork panels 2.4 m +- 0.5 m wide with a horizontal joint
// at 0.9-1.9 m in each, joints 2 cm wide and 0.15-0.4 degC cooler (each
// its own depth); rising damp (cooler by evaporation) up to 0.2-0.6 m and
// run-off streaks below the ceiling, both irregular.
constexpr double kPanelWidth = 2.4, kPanelSpread = 0.5, kJointWidth = 0.02;
constexpr double kDampHeight = 0.4, kDampDepth = 0.6, kStreakDepth = 0.5;
// Ceiling: downstand beams 2.5 m +- 0.6 m apart, 0.3 m wide and 0.5 degC warmer.
constexpr double kBeamSpacing = 2.5, kBeamSpread = 0.6, kBeamWidth = 0.3, kBeamRise = 0.5;
// Floor: saw-cut joints 6 m +- 0.8 m apart, 0.3 degC cooler.
constexpr double kFloorJointSpacing = 6.0, kFloorJointSpread = 0.8, kFloorJointDepth = 0.3;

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
// 64 unit gradients for gradient_noise() (directions (k + 0.5) 2 pi / 64).
const std::array<cv::Vec2d, 64>& gradients() {
  static const std::array<cv::Vec2d, 64> table = [] {
    std::array<cv::Vec2d, 64> g;
    for (std::size_t k = 0; k < g.size(); ++k) {
      const double a = (static_cast<double>(k) + 0.5) * 2.0 * M_PI / static_cast<double>(g.size());
      g[k] = {std::cos(a), std::sin(a)};
    }
    return g;
  }();
  return table;
}
double quintic(double t) { return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); }
}  // namespace

double gradient_noise(double x, double y, std::uint64_t seed) {
  const std::int64_t ix = floor_int(x), iy = floor_int(y);
  const double fx = x - static_cast<double>(ix), fy = y - static_cast<double>(iy);
  const auto& g = gradients();
  auto dot = [&](std::int64_t cx, std::int64_t cy, double dx, double dy) {
    const std::uint64_t h = mix64(seed ^ (static_cast<std::uint64_t>(cx) * 0x9e3779b97f4a7c15ULL) ^
                                  (static_cast<std::uint64_t>(cy) * 0xc2b2ae3d27d4eb4fULL));
    const cv::Vec2d& d = g[h >> 58];
    return d[0] * dx + d[1] * dy;
  };
  const double a = dot(ix, iy, fx, fy), b = dot(ix + 1, iy, fx - 1, fy);
  const double c = dot(ix, iy + 1, fx, fy - 1), d = dot(ix + 1, iy + 1, fx - 1, fy - 1);
  const double sx = quintic(fx), sy = quintic(fy);
  const double top = a + (b - a) * sx, bottom = c + (d - c) * sx;
  // 2D gradient noise stays within +-sqrt(2) / 2: scaled to about +-1.
  return 1.4 * (top + (bottom - top) * sy);
}

FractalKey::FractalKey(std::uint64_t seed, double longest_m, int octaves, double gain_per_octave)
    : count(std::clamp(octaves, 1, static_cast<int>(octave.size()))), frequency(1.0 / longest_m), gain(gain_per_octave) {
  constexpr double kGoldenAngle = 2.399963229728653;  // pi (3 - sqrt 5): no two octaves share a direction
  const double turn = 2.0 * M_PI * unit_from_hash(hash_key(seed, 0));
  for (int k = 0; k < count; ++k) {
    Octave& o = octave[static_cast<std::size_t>(k)];
    const double angle = turn + kGoldenAngle * k;
    o.cos = std::cos(angle);
    o.sin = std::sin(angle);
    o.ox = 1000.0 * unit_from_hash(hash_key(seed, 1, static_cast<std::uint64_t>(k)));
    o.oy = 1000.0 * unit_from_hash(hash_key(seed, 2, static_cast<std::uint64_t>(k)));
    o.seed = hash_key(seed, 3, static_cast<std::uint64_t>(k));
  }
}

double fractal_noise(double u, double v, const FractalKey& key) {
  double sum = 0.0, amplitude = 1.0, f = key.frequency;
  for (int k = 0; k < key.count; ++k) {
    const FractalKey::Octave& o = key.octave[static_cast<std::size_t>(k)];
    sum += amplitude * gradient_noise(f * (o.cos * u - o.sin * v) + o.ox, f * (o.sin * u + o.cos * v) + o.oy, o.seed);
    f *= 2.0;
    amplitude *= key.gain;
  }
  return sum;
}

namespace {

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
  add_fixtures();
  for (Box& b : boxes_) {
    b.cos_yaw = std::cos(b.yaw);
    b.sin_yaw = std::sin(b.yaw);
  }
  for (std::size_t m = 0; m < noise_.size(); ++m) {
    MaterialNoise& n = noise_[m];
    n.seed = hash_key(seed_, 0x5ce7e, m);
    n.detail = FractalKey(hash_key(n.seed, 1), kDetailLattice, kDetailOctaves);
    n.heat = FractalKey(hash_key(n.seed, 3), kHeatTextureLattice, kHeatTextureOctaves, kHeatTextureGain);
    n.stain = FractalKey(hash_key(n.seed, 2), 0.8, 3);
    n.extra0 = NoiseKey(hash_key(n.seed, 4));
    n.extra1 = NoiseKey(hash_key(n.seed, 5));
  }
  for (std::size_t k = 0; k < smoke_.size(); ++k) smoke_[k] = NoiseKey(hash_key(seed_, 0x5a1, k));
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
  // A recently parked car: the engine bay at its front and the front brakes
  // are hot (warm_c 8: about 25 degC above the body on the hood, 15 at the
  // brake discs), and so is the floor under the engine.
  if (!burning && warm_c > 0.0) {
    const cv::Vec2d engine = at(1.55, 0.0);
    spots_.push_back({{engine[0], engine[1], 0.6}, 0.75, 3.0 * warm_c});
    for (double across : {-0.84, 0.84}) {
      const cv::Vec2d brake = at(1.35, across);
      spots_.push_back({{brake[0], brake[1], 0.32}, 0.22, 2.0 * warm_c});
    }
  }
}

// Fittings of the garage (sec. 4.1.5): light fittings under the ceiling,
// which warm it around them; ventilation grilles (one blowing warm air, one
// drawing in cold); cable trays; signs; floor drains (wet, cold by
// evaporation). Irregularly placed, few (each object costs culling).
void Scene::add_fixtures() {
  for (auto [x, y] : {std::pair{4.6, 5.3}, {9.7, 10.4}, {14.4, 4.6}, {15.6, 11.1}}) {
    boxes_.push_back({"light", Material::Light, {x, y, kHeight - 0.035}, {0.6, 0.08, 0.035}, 0.0, 34.0});
    spots_.push_back({{x, y, kHeight}, 0.6, 4.0});
  }
  boxes_.push_back({"vent_warm", Material::Vent, {6.2, kWidth - 0.03, 2.3}, {0.35, 0.03, 0.2}, 0.0, 21.0});
  spots_.push_back({{6.2, kWidth, 2.6}, 0.7, 2.5});
  boxes_.push_back({"vent_cold", Material::Vent, {kLength - 0.03, 11.6, 2.45}, {0.03, 0.3, 0.25}, 0.0, 10.0});
  spots_.push_back({{kLength, 11.6, 2.0}, 0.6, -1.5});
  boxes_.push_back({"tray_x", Material::Tray, {10.5, 4.3, kHeight - 0.22}, {8.0, 0.15, 0.025}, 0.0, 16.0});
  boxes_.push_back({"tray_y", Material::Tray, {8.4, 8.2, kHeight - 0.3}, {5.8, 0.12, 0.025}, M_PI / 2, 16.0});
  boxes_.push_back({"sign_exit", Material::Sign, {0.012, 10.9, 1.95}, {0.012, 0.35, 0.2}, 0.0, 13.0});
  boxes_.push_back({"sign_bay", Material::Sign, {13.6, 0.012, 2.05}, {0.45, 0.012, 0.18}, 0.0, 13.5});
  for (auto [x, y] : {std::pair{7.7, 7.1}, {14.3, 10.6}, {4.9, 3.6}}) spots_.push_back({{x, y, 0.0}, 0.45, -1.8});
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

double Scene::spot_heating(const cv::Vec3d& p) const {
  double T = 0.0;
  for (const ThermalSpot& spot : spots_) {
    const cv::Vec3d d = p - spot.centre;
    const double q = d.dot(d) / (spot.radius * spot.radius);
    if (q < 9.0) T += spot.rise_c * std::exp(-q);
  }
  return T;
}

double Scene::smooth_temperature(Material m, const cv::Vec3d& p, double u, double v, double base_c) const {
  const MaterialNoise& n = noise_[static_cast<std::size_t>(m)];
  double T = base_c + heat_.ambient_rise_c + detail_amplitude(m) * fractal_noise(u, v, n.detail);
  switch (m) {
    case Material::Fire:
      break;  // see surface_temperature()
    case Material::Concrete: {
      // Painted bay lines (lower emissivity) and saw-cut joints.
      T -= 0.9 * (seam(v - 0.4, 2.8, 0.10) + seam(u, 5.0, 0.10) * (v < 3.2 || v > 11.8 ? 1.0 : 0.0));
      const double du = jittered_line_distance(u, kFloorJointSpacing, kFloorJointSpread, n.seed, nullptr);
      const double dv = jittered_line_distance(v, kFloorJointSpacing, kFloorJointSpread, n.seed + 1, nullptr);
      T -= kFloorJointDepth * std::max(joint(du, kJointWidth), joint(dv, kJointWidth));
      break;
    }
    case Material::Wall: {
      std::int64_t panel = 0;
      const double d_vertical = jittered_line_distance(u, kPanelWidth, kPanelSpread, n.seed, &panel);
      const std::uint64_t h = hash_key(n.seed, 7, static_cast<std::uint64_t>(panel + (1 << 20)));
      const double joint_height = 0.9 + 1.0 * unit_from_hash(h);
      const double depth = 0.15 + 0.25 * unit_from_hash(mix64(h));
      T -= depth * std::max(joint(d_vertical, kJointWidth), joint(std::abs(v - joint_height), kJointWidth));
      // Rising damp up to an irregular line, run-off streaks from the ceiling.
      const double damp_top = kDampHeight * (1.0 + 0.5 * fractal_noise(u, 0.0, n.stain));
      T -= kDampDepth * (1.0 - smoothstep(0.5 * damp_top, damp_top, v));
      T -= kStreakDepth * std::max(0.0, fractal_noise(u, 0.15 * v, n.stain)) * smoothstep(0.5, kHeight, v);
      break;
    }
    case Material::Ceiling:
      T += kBeamRise * joint(jittered_line_distance(u, kBeamSpacing, kBeamSpread, n.seed, nullptr), kBeamWidth);
      break;
    case Material::CarWindow:
      // Glass reflects the (cold) ceiling: smooth reflections.
      T += 1.2 * noise(u * 0.8, v * 2.0, n.extra0);
      break;
    case Material::Container:
      // Corrugated steel: ribs every 0.3 m.
      T += 0.7 * std::sin(2 * M_PI * u / 0.3);
      break;
    case Material::Sign: {
      // A pictogram and lettering in paint of another emissivity: bars at
      // hashed places, different on each sign.
      const std::int64_t cell = floor_int(u / 0.07) * 7 + floor_int(v / 0.09);
      T += 2.5 * (unit_from_hash(hash_key(n.seed, 9, static_cast<std::uint64_t>(cell + (1 << 20)))) < 0.35 ? 1.0 : 0.0);
      break;
    }
    default:
      break;
  }
  T += spot_heating(p);
  // Heating by the fires and by the smoke above, with the texture of heated structure.
  const double smoke_heat =
      (heat_.smoke_c - 15.0) * kSmokeHeating * smoothstep(heat_.smoke_bottom_z - kHeatedDepth, kHeight, p[2]);
  const double texture = 0.7 + kHeatTextureDepth * fractal_noise(u, v, n.heat);
  return T + (fire_heating(p) + smoke_heat) * heating_response(m) * texture;
}

double Scene::fine_temperature(const Hit& h, double smooth) const {
  const double u = h.u, v = h.v;
  double T = 0.0;
  switch (h.material) {
    case Material::Fire:
      return 0.0;
    case Material::Concrete:
    case Material::Wall:
    case Material::Ceiling:
    case Material::Light:
    case Material::Sign:
      break;  // all in the maps
    case Material::Tray:
      T = seam_detail<Material::Tray>(u, v);
      break;
    case Material::Vent:
      T = seam_detail<Material::Vent>(u, v);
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
  if (h.edge_distance < kRimWidth) T += rim_rise(smooth);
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
  return smooth + fine_temperature(h, smooth);
}

double Scene::smoke_structure(double x, double y, double t_s) const {
  double sum = 0.0;
  for (int k = 0; k < kSmokeOctaves; ++k) {
    const SmokeOctave& o = kSmokeOctave[k];
    const double u = o.frequency * (o.cos * x - o.sin * y) + o.drift_u * t_s;
    const double v = o.frequency * (o.sin * x + o.cos * y) + o.drift_v * t_s;
    sum += o.amplitude * noise(u, v, smoke_[static_cast<std::size_t>(k)]);
  }
  return sum;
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
      const cv::Vec3d middle = o + 0.5 * (t_enter + h.depth) * d;
      const double plumes = smoke_structure(middle[0], middle[1], t_s);
      const double smoke_T = heat_.smoke_c + plume_.sample(h.point[0], h.point[1]) +
                             kSmokeTextureShare * (heat_.smoke_c - 15.0) * plumes;
      const double absorption = heat_.smoke_absorption * (1.0 + kSmokeDensity * plumes);
      const double opacity = 1.0 - std::exp(static_cast<float>(-absorption * length));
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
