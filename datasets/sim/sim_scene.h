#pragma once
// The mock-up parking garage (fig. 4.1): boxes and vertical cylinders inside
// a 20 x 15 x 3 m room. Surfaces carry a temperature, not a colour: a base
// temperature per material plus procedural detail at several scales (noise,
// seams, edges, windows, tyres), heating around the fires, and a hot smoke
// layer under the ceiling whose depth and temperature grow with the heat level.

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/params.h"
#include "datasets/sim/sim_options.h"

namespace firebot::sim {

enum class Material {
  Concrete,      // floor
  Wall,          // block walls with mortar seams
  Ceiling,       // concrete slab with beams
  Pillar,
  CarBody,
  CarWindow,     // glass: low emissivity, shows the cold reflected ceiling
  Tyre,
  Container,     // corrugated steel
  Pallet,        // wooden slats
  Scooter,
  Door,          // sectional garage door
  Pipe,          // warm pipes under the ceiling
  Fire,          // burning barrel or car
};

struct Box {
  std::string name;
  Material material;
  cv::Vec3d center;        // world
  cv::Vec3d half;          // half extents in its own frame
  double yaw = 0.0;        // rotation about z
  double base_c = 15.0;    // base temperature [degC]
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

struct Hit {
  bool valid = false;
  double depth = 0;       // ray parameter = camera z for rays (x, y, 1)
  cv::Vec3d point;        // world
  Material material = Material::Concrete;
  int object = -1;        // index into boxes (>= 0), cylinders (-2 - index), room (-1)
  double u = 0, v = 0;    // surface coordinates [m] for the texture
  double base_c = 15.0;
  double edge_distance = 1.0;  // distance to the nearest face edge [m]
  // Size of the pixel's footprint on the surface [m]; texture finer than it is
  // averaged out by the detector instead of aliasing. 0 = unknown: full detail.
  double footprint_m = 0.0;
};

struct HeatProfile {
  double smoke_bottom_z;     // the layer spans smoke_bottom_z .. ceiling
  double smoke_c;            // smoke temperature [degC]
  double smoke_absorption;   // per metre inside the layer
  double haze_per_m;         // distance haze (0 = off)
  double haze_c;
  double fire_heating;       // scale of the heating around fires
  double ambient_rise_c;     // general warming of the garage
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
  // Objects whose bounding sphere meets the cone around the unit vector
  // `axis` from `origin` with half-angle `half_angle` [rad].
  void objects_in_cone(const cv::Vec3d& origin, const cv::Vec3d& axis, double half_angle, std::vector<int>& out) const;
  // Apparent temperature seen along the ray: surface, then smoke and haze.
  double apparent_temperature(const cv::Vec3d& origin, const cv::Vec3d& dir, const Hit& hit, double t_s) const;
  double surface_temperature(const Hit& hit, double t_s) const;

  const std::vector<Box>& boxes() const { return boxes_; }
  const std::vector<Cylinder>& cylinders() const { return cylinders_; }
  const std::vector<FireSource>& fires() const { return fires_; }
  const HeatProfile& heat() const { return heat_; }
  Json to_json() const;

 private:
  void add_car(const std::string& name, double x, double y, double yaw, bool burning, double warm_c);
  Hit cast_room(const cv::Vec3d& o, const cv::Vec3d& d) const;
  void cast_box(std::size_t i, const cv::Vec3d& o, const cv::Vec3d& d, Hit& best) const;
  void cast_cylinder(std::size_t i, const cv::Vec3d& o, const cv::Vec3d& d, Hit& best) const;
  std::vector<cv::Vec4d> spheres_;  // bounding spheres: box i at i, cylinder i at boxes + i
  std::vector<Box> boxes_;
  std::vector<Cylinder> cylinders_;
  std::vector<FireSource> fires_;
  HeatProfile heat_{};
  std::uint64_t seed_;
};

// Smooth value noise in [-1, 1] on a unit lattice (hash-based, deterministic).
double value_noise(double x, double y, std::uint64_t seed);

}  // namespace firebot::sim
