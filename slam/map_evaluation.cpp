#include "slam/map_evaluation.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include "core/error.h"

namespace fs = std::filesystem;

namespace firebot::slam {

// ---- scene geometry --------------------------------------------------------------

namespace {

std::string object_label(const Json& object, std::size_t k) {
  std::string label = "objects[" + std::to_string(k) + "]";
  if (object.is_object() && object.contains("name") && object["name"].is_string())
    label += " (" + object["name"].get<std::string>() + ")";
  return label;
}

double number_field(const Json& object, const char* key, const std::string& where, const fs::path& file) {
  if (!object.contains(key) || !object[key].is_number() || !std::isfinite(object[key].get<double>()))
    throw DataError(file, where + ": needs a finite number \"" + key + "\"");
  return object[key].get<double>();
}

// A fixed-size array of finite numbers.
std::vector<double> numbers_field(const Json& object, const char* key, std::size_t n, const std::string& where,
                                  const fs::path& file) {
  const std::string problem = where + ": needs \"" + key + "\" as " + std::to_string(n) + " finite numbers";
  if (!object.contains(key) || !object[key].is_array() || object[key].size() != n) throw DataError(file, problem);
  std::vector<double> v;
  for (const Json& x : object[key]) {
    if (!x.is_number() || !std::isfinite(x.get<double>())) throw DataError(file, problem);
    v.push_back(x.get<double>());
  }
  return v;
}

std::string name_of(const Json& object) {
  return object.contains("name") && object["name"].is_string() ? object["name"].get<std::string>() : "";
}

bool fire_of(const Json& object) { return object.contains("fire") && object["fire"].is_boolean() && object["fire"].get<bool>(); }

SceneBox box_from_json(const Json& o, const std::string& where, const fs::path& file) {
  SceneBox b;
  b.name = name_of(o);
  b.fire = fire_of(o);
  const auto c = numbers_field(o, "center", 3, where, file);
  const auto h = numbers_field(o, "half_extents", 3, where, file);
  b.center = {c[0], c[1], c[2]};
  b.half = {h[0], h[1], h[2]};
  if ((b.half.array() < 0).any()) throw DataError(file, where + ": negative \"half_extents\"");
  b.yaw = o.contains("yaw_rad") ? number_field(o, "yaw_rad", where, file) : 0.0;
  return b;
}

SceneCylinder cylinder_from_json(const Json& o, const std::string& where, const fs::path& file) {
  SceneCylinder c;
  c.name = name_of(o);
  c.fire = fire_of(o);
  const auto xy = numbers_field(o, "center_xy", 2, where, file);
  const auto z = numbers_field(o, "z_range", 2, where, file);
  c.cx = xy[0];
  c.cy = xy[1];
  c.z0 = z[0];
  c.z1 = z[1];
  c.radius = number_field(o, "radius", where, file);
  if (c.radius < 0 || c.z1 < c.z0) throw DataError(file, where + ": negative \"radius\" or decreasing \"z_range\"");
  return c;
}

}  // namespace

SceneGeometry scene_geometry_from_json(const Json& scene, const fs::path& file) {
  if (!scene.is_object()) throw DataError(file, "not a scene (expected a JSON object)");
  SceneGeometry g;
  if (scene.contains("room")) {
    const Json& room = scene["room"];
    if (!room.is_object()) throw DataError(file, "\"room\" is not an object");
    g.room = {number_field(room, "length_x_m", "room", file), number_field(room, "width_y_m", "room", file),
              number_field(room, "height_z_m", "room", file)};
  }
  if (!scene.contains("objects") || !scene["objects"].is_array())
    throw DataError(file, "no \"objects\" array: not a scene.json of `firebot simulate`");
  const Json& objects = scene["objects"];
  for (std::size_t k = 0; k < objects.size(); ++k) {
    const Json& o = objects[k];
    const std::string where = object_label(o, k);
    const std::string shape = o.is_object() && o.contains("shape") && o["shape"].is_string() ? o["shape"].get<std::string>() : "";
    if (shape == "box") g.boxes.push_back(box_from_json(o, where, file));
    else if (shape == "vertical_cylinder") g.cylinders.push_back(cylinder_from_json(o, where, file));
    else throw DataError(file, where + ": unknown \"shape\" \"" + shape + "\" (valid: box, vertical_cylinder)");
  }
  return g;
}

SceneGeometry read_scene_geometry(const fs::path& scene_json) {
  return scene_geometry_from_json(read_json_file(scene_json.string()), scene_json);
}

SceneGeometry scene_geometry(const sim::Scene& scene) {
  SceneGeometry g;
  for (const sim::Box& b : scene.boxes())
    g.boxes.push_back({b.name, {b.center[0], b.center[1], b.center[2]}, {b.half[0], b.half[1], b.half[2]}, b.yaw,
                       b.material == sim::Material::Fire});
  for (const sim::Cylinder& c : scene.cylinders())
    g.cylinders.push_back({c.name, c.cx, c.cy, c.radius, c.z0, c.z1, c.material == sim::Material::Fire});
  return g;
}

// ---- distances ---------------------------------------------------------------------

double distance_to_surface(const SceneBox& box, const Eigen::Vector3d& p) {
  const double c = std::cos(box.yaw), s = std::sin(box.yaw);
  const Eigen::Vector3d r = p - box.center;
  const Eigen::Vector3d local(c * r.x() + s * r.y(), -s * r.x() + c * r.y(), r.z());  // rotate by -yaw
  const Eigen::Vector3d d = local.cwiseAbs() - box.half;  // > 0: outside along that axis
  if ((d.array() > 0).any()) return d.cwiseMax(0.0).norm();
  return -d.maxCoeff();  // inside: to the nearest face
}

double distance_to_surface(const SceneCylinder& cylinder, const Eigen::Vector3d& p) {
  // The solid is a rectangle [0, radius] x [z0, z1] revolved about the axis:
  // the distance is the 2-D one in the half-plane through p and the axis.
  const double dr = std::hypot(p.x() - cylinder.cx, p.y() - cylinder.cy) - cylinder.radius;
  const double dz = std::abs(p.z() - 0.5 * (cylinder.z0 + cylinder.z1)) - 0.5 * (cylinder.z1 - cylinder.z0);
  if (dr > 0 || dz > 0) return std::hypot(std::max(dr, 0.0), std::max(dz, 0.0));
  return std::min(-dr, -dz);
}

double distance_to_scene(const SceneGeometry& scene, const Eigen::Vector3d& p) {
  // The room's six faces are the surface of the box spanning it.
  const SceneBox room{"room", 0.5 * scene.room, 0.5 * scene.room, 0.0, false};
  double best = distance_to_surface(room, p);
  for (const SceneBox& b : scene.boxes) best = std::min(best, distance_to_surface(b, p));
  for (const SceneCylinder& c : scene.cylinders) best = std::min(best, distance_to_surface(c, p));
  return best;
}

std::vector<double> map_distances(const std::vector<Eigen::Vector3d>& world_points, const SceneGeometry& scene) {
  std::vector<double> d;
  d.reserve(world_points.size());
  for (const Eigen::Vector3d& p : world_points) d.push_back(distance_to_scene(scene, p));
  return d;
}

MapErrorStats map_error_stats(std::vector<double> distances) {
  MapErrorStats m;
  m.points = distances.size();
  if (distances.empty()) return m;
  const ErrorStats s = error_stats(distances);
  m.median = s.median;
  m.mean = s.mean;
  m.rmse = s.rmse;
  m.max = s.max;
  std::sort(distances.begin(), distances.end());
  const auto rank = static_cast<std::size_t>(std::ceil(0.9 * static_cast<double>(distances.size())));
  m.p90 = distances[std::max<std::size_t>(rank, 1) - 1];
  auto share = [&](double limit) {
    const auto n = std::upper_bound(distances.begin(), distances.end(), limit) - distances.begin();
    return static_cast<double>(n) / static_cast<double>(distances.size());
  };
  m.within_5cm = share(0.05);
  m.within_10cm = share(0.10);
  m.within_25cm = share(0.25);
  return m;
}

// ---- PLY -------------------------------------------------------------------------

namespace {

enum class PlyFormat { Ascii, BinaryLittle, BinaryBig };

struct PlyProperty {
  std::string name;
  int size = 0;     // bytes in binary
  char kind = 'i';  // 'i' signed, 'u' unsigned, 'f' float
  bool list = false;
};

struct PlyElement {
  std::string name;
  std::size_t count = 0;
  std::vector<PlyProperty> properties;
  std::size_t stride() const {
    std::size_t s = 0;
    for (const PlyProperty& p : properties) s += static_cast<std::size_t>(p.size);
    return s;
  }
  int index_of(const std::string& property) const {
    for (std::size_t k = 0; k < properties.size(); ++k)
      if (properties[k].name == property) return static_cast<int>(k);
    return -1;
  }
};

struct PlyHeader {
  PlyFormat format = PlyFormat::Ascii;
  std::vector<PlyElement> elements;
};

// Size and kind of a PLY scalar type (both spellings of the spec); false if unknown.
bool ply_type(const std::string& t, PlyProperty& p) {
  struct Type {
    const char* a;
    const char* b;
    int size;
    char kind;
  };
  static const Type kTypes[] = {{"char", "int8", 1, 'i'},    {"uchar", "uint8", 1, 'u'},  {"short", "int16", 2, 'i'},
                                {"ushort", "uint16", 2, 'u'}, {"int", "int32", 4, 'i'},   {"uint", "uint32", 4, 'u'},
                                {"float", "float32", 4, 'f'}, {"double", "float64", 8, 'f'}};
  for (const Type& type : kTypes)
    if (t == type.a || t == type.b) {
      p.size = type.size;
      p.kind = type.kind;
      return true;
    }
  return false;
}

PlyHeader read_ply_header(std::istream& in, const fs::path& file) {
  std::string line;
  auto next = [&]() -> bool {
    if (!std::getline(in, line)) return false;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    return true;
  };
  if (!next() || line != "ply") throw DataError(file, "not a PLY file (no \"ply\" magic line)");
  PlyHeader h;
  bool format_seen = false;
  for (int guard = 0;; ++guard) {
    if (guard > 10000 || !next()) throw DataError(file, "PLY header without \"end_header\"");
    std::istringstream words(line);
    std::string keyword;
    words >> keyword;
    if (keyword == "end_header") break;
    if (keyword.empty() || keyword == "comment" || keyword == "obj_info") continue;
    if (keyword == "format") {
      std::string format, version;
      words >> format >> version;
      if (format == "ascii") h.format = PlyFormat::Ascii;
      else if (format == "binary_little_endian") h.format = PlyFormat::BinaryLittle;
      else if (format == "binary_big_endian") h.format = PlyFormat::BinaryBig;
      else throw DataError(file, "unknown PLY format \"" + format + "\"");
      format_seen = true;
    } else if (keyword == "element") {
      PlyElement e;
      long long count = -1;
      if (!(words >> e.name >> count) || count < 0) throw DataError(file, "malformed PLY line \"" + line + "\"");
      e.count = static_cast<std::size_t>(count);
      h.elements.push_back(e);
    } else if (keyword == "property") {
      if (h.elements.empty()) throw DataError(file, "PLY property before any element");
      PlyProperty p;
      std::string type;
      words >> type;
      if (type == "list") {
        std::string count_type, item_type;
        words >> count_type >> item_type;
        p.list = true;
      } else if (!ply_type(type, p)) {
        throw DataError(file, "unknown PLY property type \"" + type + "\"");
      }
      if (!(words >> p.name)) throw DataError(file, "malformed PLY line \"" + line + "\"");
      h.elements.back().properties.push_back(p);
    } else {
      throw DataError(file, "unknown PLY header line \"" + line + "\"");
    }
  }
  if (!format_seen) throw DataError(file, "PLY header without a \"format\" line");
  return h;
}

double read_scalar(const unsigned char* bytes, const PlyProperty& p, bool swap) {
  unsigned char b[8];
  std::memcpy(b, bytes, static_cast<std::size_t>(p.size));
  if (swap) std::reverse(b, b + p.size);
  if (p.size == 4 && p.kind == 'f') {
    float f;
    std::memcpy(&f, b, 4);
    return f;
  }
  double d;
  std::memcpy(&d, b, 8);
  return d;
}

bool host_is_little_endian() {
  const std::uint16_t one = 1;
  unsigned char first;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

// Indices of x, y, z in the vertex element, which must be float or double.
std::array<int, 3> xyz_indices(const PlyElement& vertex, const fs::path& file) {
  std::array<int, 3> idx{};
  const char* names[3] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a) {
    idx[a] = vertex.index_of(names[a]);
    if (idx[a] < 0) throw DataError(file, std::string("PLY vertex element has no property \"") + names[a] + "\"");
    if (vertex.properties[static_cast<std::size_t>(idx[a])].kind != 'f')
      throw DataError(file, std::string("PLY vertex property \"") + names[a] + "\" is not float or double");
  }
  for (const PlyProperty& p : vertex.properties)
    if (p.list) throw DataError(file, "PLY vertex element has a list property \"" + p.name + "\" (not supported)");
  return idx;
}

void check_point(const Eigen::Vector3d& p, std::size_t k, const fs::path& file) {
  if (!p.allFinite()) throw DataError(file, "PLY vertex " + std::to_string(k) + " has a non-finite coordinate");
}

std::vector<Eigen::Vector3d> read_binary_vertices(std::istream& in, const PlyHeader& h, std::size_t vertex_index,
                                                  std::uintmax_t bytes_left, const fs::path& file) {
  for (std::size_t e = 0; e < vertex_index; ++e) {  // elements before the vertices: fixed size only
    for (const PlyProperty& p : h.elements[e].properties)
      if (p.list) throw DataError(file, "PLY element \"" + h.elements[e].name + "\" with lists before the vertices (not supported)");
    in.seekg(static_cast<std::streamoff>(h.elements[e].count * h.elements[e].stride()), std::ios::cur);
  }
  const PlyElement& vertex = h.elements[vertex_index];
  const std::array<int, 3> idx = xyz_indices(vertex, file);
  const std::size_t stride = vertex.stride();
  if (stride == 0 || vertex.count > bytes_left / stride)
    throw DataError(file, "PLY truncated: " + std::to_string(vertex.count) + " vertices of " + std::to_string(stride) +
                              " bytes declared, " + std::to_string(bytes_left) + " bytes of data");
  std::vector<std::size_t> offset(vertex.properties.size(), 0);
  for (std::size_t k = 1; k < offset.size(); ++k) offset[k] = offset[k - 1] + static_cast<std::size_t>(vertex.properties[k - 1].size);
  std::vector<unsigned char> data(vertex.count * stride);
  in.read(reinterpret_cast<char*>(data.data()), static_cast<std::streamsize>(data.size()));
  if (static_cast<std::size_t>(in.gcount()) != data.size())
    throw DataError(file, "PLY truncated: the vertex data ends early");
  const bool swap = (h.format == PlyFormat::BinaryLittle) != host_is_little_endian();
  std::vector<Eigen::Vector3d> points(vertex.count);
  for (std::size_t k = 0; k < vertex.count; ++k) {
    const unsigned char* row = data.data() + k * stride;
    for (int a = 0; a < 3; ++a) {
      const auto i = static_cast<std::size_t>(idx[a]);
      points[k][a] = read_scalar(row + offset[i], vertex.properties[i], swap);
    }
    check_point(points[k], k, file);
  }
  return points;
}

std::vector<Eigen::Vector3d> read_ascii_vertices(std::istream& in, const PlyHeader& h, std::size_t vertex_index,
                                                 const fs::path& file) {
  std::string line;
  for (std::size_t e = 0; e < vertex_index; ++e)
    for (std::size_t k = 0; k < h.elements[e].count; ++k)
      if (!std::getline(in, line)) throw DataError(file, "PLY truncated before the vertices");
  const PlyElement& vertex = h.elements[vertex_index];
  const std::array<int, 3> idx = xyz_indices(vertex, file);
  std::vector<Eigen::Vector3d> points;  // not reserved: the count is not checked against the file yet
  std::vector<std::string> tokens(vertex.properties.size());
  for (std::size_t k = 0; k < vertex.count; ++k) {
    if (!std::getline(in, line)) throw DataError(file, "PLY truncated: vertex " + std::to_string(k) + " missing");
    std::istringstream words(line);
    Eigen::Vector3d& p = points.emplace_back();
    for (std::string& t : tokens)
      if (!(words >> t)) throw DataError(file, "PLY vertex " + std::to_string(k) + " has too few values");
    for (int a = 0; a < 3; ++a) {
      const std::string& t = tokens[static_cast<std::size_t>(idx[a])];
      char* end = nullptr;
      p[a] = std::strtod(t.c_str(), &end);
      if (end != t.c_str() + t.size()) throw DataError(file, "PLY vertex " + std::to_string(k) + ": \"" + t + "\" is not a number");
    }
    check_point(p, k, file);
  }
  return points;
}

}  // namespace

std::vector<Eigen::Vector3d> read_ply_points(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw DataError(file, "cannot open the map");
  const PlyHeader h = read_ply_header(in, file);
  std::size_t vertex_index = h.elements.size();
  for (std::size_t e = 0; e < h.elements.size(); ++e)
    if (h.elements[e].name == "vertex") {
      vertex_index = e;
      break;
    }
  if (vertex_index == h.elements.size()) throw DataError(file, "PLY without a \"vertex\" element");
  if (h.format == PlyFormat::Ascii) return read_ascii_vertices(in, h, vertex_index, file);
  std::error_code ec;
  const std::uintmax_t size = fs::file_size(file, ec);
  const auto header_end = static_cast<std::uintmax_t>(in.tellg());
  return read_binary_vertices(in, h, vertex_index, ec || size < header_end ? 0 : size - header_end, file);
}

// ---- the command's work ------------------------------------------------------------------

namespace {

Json map_stats_json(const MapErrorStats& m) {
  if (m.points == 0) return nullptr;
  return Json{{"median", m.median}, {"p90", m.p90}, {"mean", m.mean}, {"rmse", m.rmse}, {"max", m.max}};
}

constexpr double kOutsideMargin = 0.25;     // [m] a point this far beyond a wall, floor or ceiling is "outside"
constexpr double kMinLateralSpread = 0.25;  // [m] below it the trajectory's positions cannot fix a rotation

std::size_t outside_room(const std::vector<Eigen::Vector3d>& points, const SceneGeometry& scene) {
  std::size_t n = 0;
  for (const Eigen::Vector3d& p : points)
    if ((p.array() < -kOutsideMargin).any() || (p.array() > scene.room.array() + kOutsideMargin).any()) ++n;
  return n;
}

// The SE3 from positions (Umeyama), or from orientations when the
// positions lie on a line: then a rotation about it is free, and a map point
// metres away from the line would move by metres with it.
AlignmentResult map_alignment(const TrajectoryEvaluation& ev, const std::vector<StampedPose>& trajectory,
                              const std::vector<StampedPose>& groundtruth, std::string& method) {
  method = "positions";
  if (ev.alignment.type != Alignment::SE3) return ev.alignment;
  if (ev.lateral_spread_m >= kMinLateralSpread) return ev.alignment;
  std::vector<StampedPose> from, to;
  for (auto [i, j] : ev.pairs) {
    from.push_back(trajectory[i]);
    to.push_back(groundtruth[j]);
  }
  method = "orientations";
  return align_by_orientations(from, to);
}

}  // namespace

Json evaluate_map_files(const MapEvalOptions& options) {
  // The map is of the camera's trajectory: its ground truth is the camera's.
  const GroundTruth truth = load_groundtruth(options.groundtruth, TrajectoryFrame::Camera);
  const fs::path& gt_file = truth.file;
  const fs::path scene_file = options.scene.empty() ? find_scene(gt_file) : options.scene;
  if (scene_file.empty())
    throw DataError(gt_file, "no scene.json in its dataset folder: give the simulator's scene with --scene");
  const SceneGeometry scene = read_scene_geometry(scene_file);
  const std::vector<StampedPose> trajectory = read_trajectory(options.trajectory);
  const std::vector<StampedPose>& groundtruth = truth.poses;
  EvalSettings settings;
  settings.alignment = options.alignment;
  settings.deltas.clear();
  settings.max_difference_ns = options.max_difference_ns;
  const TrajectoryEvaluation ev = evaluate_trajectories(trajectory, groundtruth, settings, options.trajectory, gt_file);
  const Json trajectory_json = to_json(ev, settings, options.trajectory, gt_file);

  std::string method;
  const AlignmentResult alignment = map_alignment(ev, trajectory, groundtruth, method);
  Json alignment_json = to_json(alignment);
  alignment_json["from"] = method;

  std::vector<Eigen::Vector3d> points = read_ply_points(options.map);
  for (Eigen::Vector3d& p : points) p = alignment.apply(p);
  const MapErrorStats m = map_error_stats(map_distances(points, scene));

  Json j{{"schema", "firebot.eval_map/1"},
         {"map_file", options.map.string()},
         {"scene_file", scene_file.string()},
         {"trajectory_file", options.trajectory.string()},
         {"groundtruth_file", gt_file.string()},
         {"alignment", alignment_json},
         {"associated", ev.pairs.size()},
         {"trajectory_ate", trajectory_json["ate"]},
         {"points", m.points},
         {"outside_room", outside_room(points, scene)},
         {"outside_room_margin_m", kOutsideMargin},
         {"distance_m", map_stats_json(m)},
         {"within_5cm", m.points ? Json(m.within_5cm) : Json(nullptr)},
         {"within_10cm", m.points ? Json(m.within_10cm) : Json(nullptr)},
         {"within_25cm", m.points ? Json(m.within_25cm) : Json(nullptr)}};

  fs::path out = options.out_dir.empty() ? options.map.parent_path() : options.out_dir;
  if (out.empty()) out = ".";
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) throw DataError(out, "cannot create the output folder: " + ec.message());
  const fs::path file = out / "eval_map.json";
  std::ofstream f(file, std::ios::binary | std::ios::trunc);
  if (!f) throw DataError(file, "cannot open for writing");
  f << j.dump(1) << '\n';
  f.close();
  if (!f) throw DataError(file, "write error");
  return j;
}

}  // namespace firebot::slam
