#pragma once
// The SLAM's map outputs: the sparse point cloud as a PLY file, the floor
// plane, and the thesis's post-filter of the map (sec. 5.5.2.1: "The floor has
// been omitted from the point clouds by removing all points with a height
// below 5 centimeters. Additionally, outlier removal was performed by
// deleting all points that have less than eight neighbors in a 25 centimeter
// radius.").

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace firebot::slam {

// One map point as written to the map file.
struct CloudPoint {
  Eigen::Vector3f position = Eigen::Vector3f::Zero();  // world frame [m]
  float intensity = 0.f;            // thermal grey value 0-255 of the 8-bit (AGC'd) view at the first observation
  std::uint32_t observations = 0;   // number of keyframes that see the point
  std::uint32_t map_id = 0;         // the atlas map the point belongs to
};

// ---- files -------------------------------------------------------------------

// Writes `bytes` to `path` through a temporary file in the same folder that is
// renamed into place, so an interrupted write (the SLAM also writes its
// outputs on SIGINT) leaves either the old file or the complete new one, never
// a truncated one. A write interrupted before the rename may leave the
// temporary ("<name>.tmp-<pid>-<n>") behind. rename() is atomic within one
// file system, which is why the temporary sits next to the target. There is
// no fsync: this guards against an interrupted process, not a power cut.
// DataError naming `path` when the folder does not exist or is not writable.
void write_file_atomically(const std::filesystem::path& path, const std::string& bytes);

// Binary little-endian PLY (the byte order is fixed, whatever the host's):
//
//   ply
//   format binary_little_endian 1.0
//   comment <what the fields mean>
//   element vertex N
//   property float x
//   property float y
//   property float z
//   property float intensity
//   property uint observations
//   property uint map_id
//   end_header
//
// then N records of 24 bytes. Standard types and names only, so CloudCompare,
// Open3D and MeshLab open it (x, y, z as the position; the other properties as
// scalar fields). Written with write_file_atomically(); DataError naming the
// file on failure.
void write_ply(const std::filesystem::path& path, const std::vector<CloudPoint>& points);

// The header text write_ply() writes for `count` points, "end_header\n" included.
std::string ply_header(std::size_t count);

// Reads a file written by write_ply(): the header must be that header (any
// comment and obj_info lines aside), the body exactly N records. DataError
// naming the file when it is missing, not such a PLY, truncated or too long.
std::vector<CloudPoint> read_ply(const std::filesystem::path& path);

// ---- floor ---------------------------------------------------------------------

// The floor as a plane: the points p with normal . p == offset.
struct FloorPlane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit, pointing up (into the room)
  double offset = 0.0;
  // Signed height of p above the floor [m]: negative below it.
  double height(const Eigen::Vector3d& p) const { return normal.dot(p) - offset; }
};

// The floor of a ground robot's run: its camera moves at a constant height
// over the floor, so the floor is the plane of the trajectory moved
// camera_height_m down along the plane's normal.
//
// - camera_positions[i] is camera i's centre in the world, camera_rotations[i]
//   its R_wc (camera to world); both the same non-zero length (ConfigError
//   otherwise, or when camera_height_m is not finite).
// - "Up" is opposite to the cameras' mean y axis (image y points down; column
//   1 of R_wc is the camera's y axis in the world). ConfigError when the mean
//   y axis is (nearly) zero: the rotations say nothing about up.
// - When the trajectory spans a plane, the normal is that of the least-squares
//   plane through the positions (SVD of the centred positions: the right
//   singular vector of the smallest singular value), turned to point up. This
//   follows the actual floor even if the camera is pitched on the robot.
// - It falls back to the mean up direction as the normal, through the mean
//   position, when the fit is not trustworthy:
//   * fewer than 3 positions;
//   * the spread across the track (second singular value / sqrt(N), the RMS
//     distance from the best-fit line) is below 0.2 m, or below 5 % of the
//     spread along it: a short or (nearly) straight drive, whose plane can
//     roll freely about the line;
//   * the fitted normal is more than 45 degrees from the cameras' up: the
//     positions lie on something that is not a floor (e.g. a vertical sweep).
FloorPlane floor_from_trajectory(const std::vector<Eigen::Vector3d>& camera_positions,
                                 const std::vector<Eigen::Matrix3d>& camera_rotations, double camera_height_m);

// A configured floor: the plane normal . p == height, i.e. height(p) is the
// height of p above the level `height` measured along `normal` (normalised
// here; ConfigError when it is zero or not finite, or height is not finite).
FloorPlane floor_at_height(const Eigen::Vector3d& normal, double height);

// ---- map filter ------------------------------------------------------------------

// The thesis's post-filter (sec. 5.5.2.1), with its values as defaults.
struct MapFilterParams {
  double min_height_above_floor_m = 0.05;  // kept: height >= this (exactly at it is kept)
  double neighbour_radius_m = 0.25;        // neighbours: other points at distance <= this
  int min_neighbours = 8;                  // kept: neighbours >= this (exactly 8 is kept)
};

// For each point, the number of *other* points (the point itself does not
// count; a duplicate at the same position does) at Euclidean distance <=
// radius, counting stops at `cap` (so dense walls do not cost a full count;
// cap <= 0: no cap). radius must be > 0 and finite (ConfigError). Points with
// a non-finite coordinate have 0 neighbours and are nobody's neighbour.
// A uniform hash grid with cells of the radius's size: every neighbour lies in
// one of the 27 cells around a point's cell, so each point checks only those.
std::vector<int> count_neighbours(const std::vector<CloudPoint>& points, double radius, int cap = 0);

// The filtered map, in input order: first every point lower than
// min_height_above_floor_m (or with a non-finite coordinate) is removed, then,
// among the remaining points only, every point with fewer than min_neighbours
// neighbours within neighbour_radius_m. The floor goes first as in the thesis:
// floor points are not the map and must not keep outliers next to the floor
// alive. One pass (removing outliers does not make more outliers). ConfigError
// for a radius <= 0, min_neighbours < 0 or a NaN height.
std::vector<CloudPoint> filter_map(const std::vector<CloudPoint>& points, const FloorPlane& floor,
                                   const MapFilterParams& params = {});

}  // namespace firebot::slam
