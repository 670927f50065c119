#pragma once
// The mock-up parking garage (fig. 4.1, sec. 4.1.5's TSC garage): boxes and
// vertical cylinders inside a 20 x 15 x 3 m room. Surfaces carry a
// temperature, not a colour: a base temperature per material plus fractal
// texture (poured concrete, stains, formwork joints), seams, edges, windows,
// tyres, warm and cold spots (lights, vents, drains, engines and brakes),
// heating around the fires, and a smoke layer under the ceiling with drifting
// plumes whose depth and temperature grow with the heat level. The smooth,
// static part of every surface's temperature is precomputed into texture
// maps when the scene is built, so that rendering reads it back.

#include <algorithm>
#include <array>
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/params.h"
#include "datasets/sim/sim_options.h"
#include "datasets/sim/simd.h"

namespace firebot::sim {

enum class Material {
  Concrete,  // floor
  Wall,      // poured concrete walls with formwork joints
  Ceiling,   // concrete slab with irregularly spaced beams
  Pillar,
  CarBody,
  CarWindow,  // glass: low emissivity, shows the cold reflected ceiling
  Tyre,
  Container,  // corrugated steel
  Pallet,     // wooden slats
  Scooter,
  Door,  // sectional garage door
  Pipe,  // warm pipes under the ceiling
  Fire,  // burning barrel or car
  Tray,   // cable trays under the ceiling: galvanised steel with cables
  Light,  // ceiling light fittings (warm)
  Vent,   // ventilation grilles on the walls
  Sign,   // painted signs on the walls
};
constexpr std::size_t kMaterialCount = 17;

struct Box {
  std::string name;
  Material material;
  cv::Vec3d center;                     // world
  cv::Vec3d half;                       // half extents in its own frame
  double yaw = 0.0;                     // rotation about z
  double base_c = 15.0;                 // base temperature [degC]
  double cos_yaw = 1.0, sin_yaw = 0.0;  // cached by the scene
};

struct Cylinder {  // vertical axis, with a top cap
  std::string name;
  Material material;
  double cx = 0, cy = 0, radius = 0.3, z0 = 0, z1 = 1;
  double base_c = 15.0;
};

struct FireSource {
  cv::Vec3d position;
  double power = 1.0;  // relative
};

// Rays from one origin (a camera centre), for rendering 4 or 8 pixels at
// once: directions (x, y, z) with camera depth 1, so that the ray parameter
// is the camera depth as in Hit::depth, and their lengths.
template <class F>
struct Rays {
  F x, y, z, length;
};
using RayPacket = Rays<simd::F4>;

struct Hit {
  bool valid = false;
  double depth = 0;  // ray parameter = camera z for rays (x, y, 1)
  cv::Vec3d point;   // world
  Material material = Material::Concrete;
  int object = -1;  // index into boxes (>= 0), cylinders (-2 - index), room (-1)
  // Texture map of the surface; the room faces are 0 floor, 1 ceiling, 2 / 3
  // walls x = 0 / L, 4 / 5 walls y = 0 / W. -1: none (flames).
  int face = -1;
  double u = 0, v = 0;  // surface coordinates [m] for the texture
  double base_c = 15.0;
  double edge_distance = 1.0;  // distance to the nearest face edge [m]
};

// The thermal state of the garage at one heat level (cold / warm / hot = TSC 1-3).
struct HeatProfile {
  double smoke_bottom_z;    // the layer spans smoke_bottom_z .. ceiling
  double smoke_c;           // smoke temperature [degC]
  double smoke_absorption;  // LWIR absorption per metre inside the layer
  double haze_per_m;        // distance haze (0 = off)
  double haze_c;
  double fire_heating;    // scale of the heating around fires
  double ambient_rise_c;  // general warming of the garage
  double plume_scale;     // strength of the hot plume above the fires
};

// A warm (rise > 0) or cold spot: rise_c * exp(-d^2 / radius^2) at distance
// d from its centre, on every surface near it (baked into the maps).
struct ThermalSpot {
  cv::Vec3d centre;
  double radius, rise_c;
};

// One field of fractal_noise(): per octave a rotation and an offset of the
// coordinates and a seed of its gradients, drawn from a seed.
struct FractalKey {
  struct Octave {
    double cos = 1, sin = 0, ox = 0, oy = 0;
    std::uint64_t seed = 0;
  };
  std::array<Octave, 8> octave{};
  int count = 0;
  double frequency = 1;  // of the first octave [1/m]
  double gain = 0.7071067811865476;  // amplitude ratio of successive octaves
  FractalKey() = default;
  FractalKey(std::uint64_t seed, double longest_m, int octaves, double gain = 0.7071067811865476);
};

// Fractal gradient noise: octave k has lattice spacing longest_m / 2^k (its
// power peaks at twice that wavelength) and amplitude gain^k; the default
// gain 2^(-1/2) makes the radially averaged power fall as f^-3 (a Brownian surface, Hurst exponent 1/2: f^-2 along any line
// through it, as measured profiles of concrete and rough natural surfaces).
// Each octave is Perlin gradient noise with quintic fade on hashed (not
// tabled) gradients, its coordinates rotated by the golden angle times k
// plus a random angle and offset, so that no lattice direction or period is
// shared between octaves and none repeats. Values are within about [-2, 2],
// the std of one octave about 0.3. For building the maps: not per pixel.
double fractal_noise(double u, double v, const FractalKey& key);
double gradient_noise(double x, double y, std::uint64_t seed);  // one octave, in about [-1, 1]

// Selects one field of value_noise(): an offset into its lattice and a
// scrambling of the lattice index, both derived from a seed.
struct NoiseKey {
  std::uint32_t ox = 0, oy = 0, scramble = 0;
  NoiseKey() = default;
  explicit NoiseKey(std::uint64_t seed);
};

// Smooth value noise in [-1, 1] on a unit lattice (deterministic): the lattice
// is a fixed 256 x 256 table of random values, so the field repeats every 256 units.
double value_noise(double x, double y, const NoiseKey& key);
double value_noise(double x, double y, std::uint64_t seed);  // = value_noise(x, y, NoiseKey(seed))

// A scalar field on a rectangle of surface coordinates, sampled every `texel`
// metres and read back bilinearly (clamped at the border).
class TextureMap {
 public:
  TextureMap() = default;
  TextureMap(double u0, double v0, double u1, double v1, double texel);
  int width() const { return width_; }
  int height() const { return height_; }
  double u_at(int i) const { return u0_ + i * texel_; }
  double v_at(int j) const { return v0_ + j * texel_; }
  float& at(int i, int j) { return values_[static_cast<std::size_t>(j) * width_ + i]; }
  double sample(double u, double v) const {
    const double x = std::clamp((u - u0_) * inv_texel_, 0.0, width_ - 1.0);
    const double y = std::clamp((v - v0_) * inv_texel_, 0.0, height_ - 1.0);
    const int i = std::min(static_cast<int>(x), width_ - 2), j = std::min(static_cast<int>(y), height_ - 2);
    const double fx = x - i, fy = y - j;
    const float* r0 = &values_[static_cast<std::size_t>(j) * width_ + i];
    const float* r1 = r0 + width_;
    const double top = r0[0] + (r0[1] - r0[0]) * fx, bottom = r1[0] + (r1[1] - r1[0]) * fx;
    return top + (bottom - top) * fy;
  }
  // sample() at 4 or 8 points, in float (sim_scene_packets.cpp).
  template <class F>
  [[gnu::always_inline]] inline F sample_lanes(F u, F v) const;

 private:
  double u0_ = 0, v0_ = 0, texel_ = 1, inv_texel_ = 1;
  int width_ = 0, height_ = 0;
  std::vector<float> values_;
};

class Scene {
 public:
  Scene(const SimOptions& options);
  static constexpr double kLength = 20.0, kWidth = 15.0, kHeight = 3.0;

  // Nearest surface along origin + t * dir, t > 0.
  Hit cast(const cv::Vec3d& origin, const cv::Vec3d& dir) const;
  // The same, testing only the listed objects (box i as i, cylinder i as
  // -1 - i) besides the room: for rays known to miss the others.
  Hit cast(const cv::Vec3d& origin, const cv::Vec3d& dir, const std::vector<int>& candidates) const;
  // Where an object can appear in a camera at C with rotation R_wc (camera
  // -> world): bounds (x min, x max, y min, y max) on the normalised image
  // plane z = 1; a ray (x, y, 1) outside them cannot hit object `id` (as
  // cast() takes it). Long objects come in several pieces.
  struct Projection {
    cv::Vec4f bounds;
    int id;
  };
  void project_objects(const cv::Matx33d& R_wc, const cv::Vec3d& C, std::vector<Projection>& out) const;
  // The renderer's fast path (sim_scene_packets.cpp): apparent temperatures
  // of 4 or 8 neighbouring pixels whose normalised rays (x, y, 1) are read
  // from x[], y[] (with their lengths), rotated by R_wc, from C, when they all
  // end on one room face with none of `candidates` (as in cast()) in the way,
  // or all on one face of one candidate box or on the side of one candidate
  // cylinder (not flames) with nothing else in front; false, writing
  // nothing, otherwise. packet_temperatures8() is compiled
  // for AVX2: call it only where the CPU has it. Per lane the two compute
  // the same bits, in float; the per-pixel code in double is the reference.
  bool packet_temperatures4(const cv::Matx33f& R_wc, const cv::Vec3f& C, const float* x, const float* y,
                            const float* length, const std::vector<int>& candidates, double t_s, float* out) const;
  [[gnu::target("avx2")]] bool packet_temperatures8(const cv::Matx33f& R_wc, const cv::Vec3f& C, const float* x,
                                                    const float* y, const float* length,
                                                    const std::vector<int>& candidates, double t_s, float* out) const;
  // Its steps for four rays, for tests: where the rays leave the room (ray
  // parameters t and the face as in Hit::face; false when they do not all
  // end on one face); whether a ray may hit object `id` nearer than t (never
  // false when one does: tested against a slightly larger box); and
  // apparent_temperature() of four rays that end on room face `face` at t.
  bool room_packet_exit(const cv::Vec3f& origin, const RayPacket& rays, simd::F4& t, int& face) const;
  bool packet_may_hit(int id, const cv::Vec3f& origin, const RayPacket& rays, simd::F4 t) const;
  simd::F4 room_packet_temperature(const cv::Vec3f& origin, const RayPacket& rays, simd::F4 t, int face,
                                   double t_s) const;
  // Apparent temperature seen along the ray: surface, then smoke and haze.
  double apparent_temperature(const cv::Vec3d& origin, const cv::Vec3d& dir, const Hit& hit, double t_s) const;
  double surface_temperature(const Hit& hit, double t_s) const;

  const std::vector<Box>& boxes() const { return boxes_; }
  const std::vector<Cylinder>& cylinders() const { return cylinders_; }
  const std::vector<FireSource>& fires() const { return fires_; }
  const HeatProfile& heat() const { return heat_; }
  Json to_json() const;

 private:
  // Noise fields of one material (each seeded from the scene seed and the material).
  struct MaterialNoise {
    FractalKey detail, heat, stain;
    NoiseKey extra0, extra1;
    std::uint64_t seed = 0;
  };
  void add_car(const std::string& name, double x, double y, double yaw, bool burning, double warm_c);
  void add_fixtures();  // lights, vents, cable trays, signs, drains
  Hit cast_room(const cv::Vec3d& o, const cv::Vec3d& d) const;
  void cast_box(std::size_t i, const cv::Vec3d& o, const cv::Vec3d& d, Hit& best) const;
  void cast_cylinder(std::size_t i, const cv::Vec3d& o, const cv::Vec3d& d, Hit& best) const;
  // Everything of a surface's temperature that changes smoothly and not with
  // time: base, multi-scale detail, broad markings, heating by the fires and
  // the smoke with its texture. Room faces read it from maps.
  double smooth_temperature(Material m, const cv::Vec3d& p, double u, double v, double base_c) const;
  // Seams and edges: sharp detail computed per pixel, on a surface of smooth temperature `smooth`.
  double fine_temperature(const Hit& h, double smooth) const;
  double fire_heating(const cv::Vec3d& p) const;
  double spot_heating(const cv::Vec3d& p) const;
  // Plumes in the smoke layer over the floor point (x, y) at time t_s: in about [-1, 1].
  double smoke_structure(double x, double y, double t_s) const;
  void build_maps();
  std::vector<Box> boxes_;
  std::vector<Cylinder> cylinders_;
  std::vector<FireSource> fires_;
  std::vector<ThermalSpot> spots_;
  HeatProfile heat_{};
  std::uint64_t seed_;
  int threads_;                          // for building the maps (0 = hardware)
  std::array<MaterialNoise, kMaterialCount> noise_;  // by Material
  std::array<NoiseKey, 3> smoke_;                    // the plumes' octaves (internal::kSmokeOctaves)
  // smooth_temperature() of every surface but the flames: the room faces
  // (index = Hit::face), then per box its six faces from box_maps_[i] on and
  // per cylinder side, top and bottom from cylinder_maps_[i] on (-1: fire).
  std::vector<TextureMap> maps_;
  std::vector<int> box_maps_, cylinder_maps_;
  TextureMap plume_;  // smoke temperature rise above the fires over the floor plan
  // packet_may_hit()'s boxes: boxes_ grown a little, then cylinders_' bounding boxes.
  struct PacketBox {
    cv::Vec3f center, half;
    float cos_yaw, sin_yaw;
  };
  std::vector<PacketBox> packet_boxes_;
  void build_packet_boxes();
  // The fast path written once for 4 and 8 lanes (always inlined, so that
  // packet_temperatures8() compiles it for AVX2).
  template <class F>
  struct ObjectLanes {  // one face of one object hit by every ray
    F t{};
    F u{}, v{}, edge{};  // surface coordinates and edge distance as in Hit
    Material material = Material::Concrete;
    int map = -1;  // index into maps_; -1: flames
  };
  template <class F>
  [[gnu::always_inline]] inline int exit_lanes(const cv::Vec3f& o, const Rays<F>& rays, F& t) const;
  template <class F>
  [[gnu::always_inline]] inline bool may_hit_lanes(int id, const cv::Vec3f& o, const Rays<F>& rays, F t) const;
  template <class F>
  [[gnu::always_inline]] inline bool box_lanes(std::size_t i, const cv::Vec3f& o, const Rays<F>& rays,
                                               ObjectLanes<F>& hit) const;
  template <class F>
  [[gnu::always_inline]] inline bool cylinder_lanes(std::size_t i, const cv::Vec3f& o, const Rays<F>& rays,
                                                    ObjectLanes<F>& hit) const;
  template <class F>
  [[gnu::always_inline]] inline F room_surface_lanes(int face, F px, F py, F pz) const;
  template <class F>
  [[gnu::always_inline]] inline F object_surface_lanes(const ObjectLanes<F>& hit) const;
  template <class F>
  [[gnu::always_inline]] inline F atmosphere_lanes(const cv::Vec3f& o, const Rays<F>& rays, F t, F px, F py, F pz, F T,
                                                   double t_s) const;
  template <class F>
  [[gnu::always_inline]] inline F temperature_lanes(const cv::Vec3f& o, const Rays<F>& rays, F t, int face,
                                                    double t_s) const;
  template <class F>
  [[gnu::always_inline]] inline bool packet_temperatures_lanes(const cv::Matx33f& R_wc, const cv::Vec3f& C,
                                                               const float* x, const float* y, const float* length,
                                                               const std::vector<int>& candidates, double t_s,
                                                               float* out) const;
};

}  // namespace firebot::sim
