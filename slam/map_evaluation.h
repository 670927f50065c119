#pragma once
// Map accuracy against the simulated garage: the SLAM's map points (map.ply,
// in its own world frame, the first left camera frame) are brought into the
// simulator's world with the SE3 alignment of the SLAM trajectory to the
// ground truth (slam/evaluation.h), then each point's distance to the
// nearest true surface of the scene is measured. When the ground-truth
// positions lie on a line (lateral_spread() < 25 cm: a straight or very short
// drive, such as the first second of a sequence that starts at rest), they
// leave the rotation about that line free and a map point metres away would
// move by metres with it; the alignment then comes from the orientations
// (align_by_orientations()), recorded as alignment.from = "orientations".
//
// The scene's geometry is read from the objects that scene.json records
// (written by the simulator from its Scene, sim::Scene::to_json()), not by
// rebuilding the simulator from the recorded options: the recorded objects
// are what was rendered for that dataset, even if the simulator's garage
// changes later, and reading them costs nothing (building a Scene renders its
// texture maps). scene_geometry(const sim::Scene&) gives the same geometry
// from a live Scene; a test checks the two agree.
//
// Surfaces: the room's floor, ceiling and four walls (the inside of an
// axis-aligned box), every box (yawed about z) and every closed vertical
// cylinder (side and caps), flames included (the renderer draws them as
// solid surfaces). Faces hidden inside overlapping objects count as surfaces
// too, so a point inside an object is near one of them: this can only make
// the error smaller, by at most the overlap.

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "core/params.h"
#include "datasets/sim/sim_scene.h"
#include "slam/evaluation.h"

namespace firebot::slam {

struct SceneBox {
  std::string name;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Vector3d half = Eigen::Vector3d::Zero();  // half extents in its own frame
  double yaw = 0;                                  // about z [rad]
  bool fire = false;
};

struct SceneCylinder {  // vertical axis, closed by caps
  std::string name;
  double cx = 0, cy = 0, radius = 0, z0 = 0, z1 = 0;
  bool fire = false;
};

struct SceneGeometry {
  Eigen::Vector3d room = {sim::Scene::kLength, sim::Scene::kWidth, sim::Scene::kHeight};  // from 0 to these
  std::vector<SceneBox> boxes;
  std::vector<SceneCylinder> cylinders;
};

// From a scene.json object ("room", "objects": shapes "box" and
// "vertical_cylinder"); DataError naming `file` when a field is missing or
// ill-typed or an object has an unknown shape.
SceneGeometry scene_geometry_from_json(const Json& scene, const std::filesystem::path& file);
SceneGeometry read_scene_geometry(const std::filesystem::path& scene_json);
// From a live simulator scene.
SceneGeometry scene_geometry(const sim::Scene& scene);

// Unsigned distance from p to the surface of a solid (inside or outside).
double distance_to_surface(const SceneBox& box, const Eigen::Vector3d& p);
double distance_to_surface(const SceneCylinder& cylinder, const Eigen::Vector3d& p);
// To the nearest surface of the scene: room faces, boxes, cylinders.
double distance_to_scene(const SceneGeometry& scene, const Eigen::Vector3d& p);

// Vertex positions (x, y, z; float or double) of a PLY file: binary little-
// or big-endian or ASCII; other vertex properties are skipped by their
// declared types, as are elements before the vertex element (which must not
// hold lists). DataError naming the file for anything malformed or truncated
// and for non-finite coordinates.
std::vector<Eigen::Vector3d> read_ply_points(const std::filesystem::path& file);

struct MapErrorStats {
  std::size_t points = 0;
  double median = 0, p90 = 0, mean = 0, rmse = 0, max = 0;
  double within_5cm = 0, within_10cm = 0, within_25cm = 0;  // shares in [0, 1]
};
// Median as in error_stats(); p90 by the nearest rank (the ceil(0.9 n)-th
// smallest); shares of distances <= 5 / 10 / 25 cm. All zero for no values.
MapErrorStats map_error_stats(std::vector<double> distances);

// Distances of the points (already in the scene's world frame) to the scene.
std::vector<double> map_distances(const std::vector<Eigen::Vector3d>& world_points, const SceneGeometry& scene);

// Everything `firebot eval-map` does.
struct MapEvalOptions {
  std::filesystem::path map;          // map.ply in the SLAM's world frame
  std::filesystem::path scene;        // scene.json; empty: find_scene() of the ground truth
  std::filesystem::path trajectory;   // the SLAM's trajectory (TUM), same frame as the map
  std::filesystem::path groundtruth;  // file or dataset folder
  std::filesystem::path out_dir;      // empty: the map's folder
  Alignment alignment = Alignment::SE3;
  TimestampNs max_difference_ns = 20'000'000;
};
// Aligns, measures, writes OUT/eval_map.json (schema firebot.eval_map/1:
// files, alignment {type, rotation, translation, scale, from}, associated,
// trajectory_ate, points, outside_room (points more than 25 cm beyond the
// room's walls, floor or ceiling), distance_m {median, p90, mean, rmse, max},
// within_5cm / 10cm / 25cm) and returns it. DataError naming the files as
// for evaluate_files(), and the ground truth when no scene.json is found.
Json evaluate_map_files(const MapEvalOptions& options);

}  // namespace firebot::slam
