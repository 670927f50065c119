#include "slam/point_cloud.h"

#include <unistd.h>

#include <Eigen/SVD>
#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>
#include <tuple>
#include <unordered_map>

#include "core/error.h"

namespace firebot::slam {
namespace fs = std::filesystem;

// ---- files -------------------------------------------------------------------

namespace {

// Unique per process and call, so two threads writing the same target do not
// share a temporary.
fs::path temporary_next_to(const fs::path& path) {
  static std::atomic<unsigned> counter{0};
  fs::path tmp = path;
  tmp += ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
  return tmp;
}

}  // namespace

void write_file_atomically(const fs::path& path, const std::string& bytes) {
  const fs::path tmp = temporary_next_to(path);
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw DataError(path, "cannot create " + tmp.filename().string() + " next to it (folder missing or not writable?)");
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.close();
    if (!out) {
      std::error_code ignored;
      fs::remove(tmp, ignored);
      throw DataError(path, "writing failed (disk full?)");
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw DataError(path, "cannot move the written file into place: " + ec.message());
  }
}

namespace {

constexpr std::size_t kRecordBytes = 6 * 4;

const char* const kComment =
    "comment firebot sparse map. x y z: world position [m]; intensity: thermal grey value 0-255 of the "
    "8-bit view at the point's first observation; observations: number of keyframes that see the point; "
    "map_id: the atlas map the point belongs to";

// The header lines after "format" and the comment: what read_ply() insists on.
const char* const kLayout[] = {"property float x",         "property float y",
                               "property float z",         "property float intensity",
                               "property uint observations", "property uint map_id"};

void put_u32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xffu));
}

std::uint32_t get_u32(const unsigned char* p) {
  return std::uint32_t{p[0]} | std::uint32_t{p[1]} << 8 | std::uint32_t{p[2]} << 16 | std::uint32_t{p[3]} << 24;
}

void put_f32(std::string& out, float v) { put_u32(out, std::bit_cast<std::uint32_t>(v)); }
float get_f32(const unsigned char* p) { return std::bit_cast<float>(get_u32(p)); }

// The header lines, without line ends ("\r\n" tolerated) and with comment and
// obj_info lines dropped. Leaves `in` at the first body byte.
std::vector<std::string> header_lines(std::istream& in, const fs::path& path) {
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.rfind("comment", 0) == 0 || line.rfind("obj_info", 0) == 0) continue;
    lines.push_back(line);
    if (line == "end_header") return lines;
    if (lines.size() > 64) break;  // not a header we wrote
  }
  throw DataError(path, "not a PLY file: no end_header");
}

// The vertex count of a header of ours; DataError for any other header.
std::size_t parse_header(const std::vector<std::string>& lines, const fs::path& path) {
  const std::size_t expected = 3 + std::size(kLayout) + 1;
  if (lines.size() != expected || lines[0] != "ply") throw DataError(path, "not a firebot map PLY (header)");
  if (lines[1] != "format binary_little_endian 1.0")
    throw DataError(path, "unsupported PLY format '" + lines[1] + "' (expected binary_little_endian 1.0)");
  std::istringstream element(lines[2]);
  std::string word, name;
  long long count = -1;
  if (!(element >> word >> name >> count) || word != "element" || name != "vertex" || count < 0 ||
      !(element >> std::ws).eof())
    throw DataError(path, "bad vertex element line '" + lines[2] + "'");
  for (std::size_t i = 0; i < std::size(kLayout); ++i)
    if (lines[3 + i] != kLayout[i])
      throw DataError(path, "unexpected property line '" + lines[3 + i] + "' (expected '" + kLayout[i] + "')");
  return static_cast<std::size_t>(count);
}

CloudPoint decode(const unsigned char* p) {
  CloudPoint c;
  c.position = {get_f32(p), get_f32(p + 4), get_f32(p + 8)};
  c.intensity = get_f32(p + 12);
  c.observations = get_u32(p + 16);
  c.map_id = get_u32(p + 20);
  return c;
}

}  // namespace

std::string ply_header(std::size_t count) {
  std::string h = "ply\nformat binary_little_endian 1.0\n";
  h += kComment;
  h += "\nelement vertex " + std::to_string(count) + "\n";
  for (const char* line : kLayout) h += std::string(line) + "\n";
  return h + "end_header\n";
}

void write_ply(const fs::path& path, const std::vector<CloudPoint>& points) {
  std::string bytes = ply_header(points.size());
  bytes.reserve(bytes.size() + points.size() * kRecordBytes);
  for (const CloudPoint& c : points) {
    for (int k = 0; k < 3; ++k) put_f32(bytes, c.position[k]);
    put_f32(bytes, c.intensity);
    put_u32(bytes, c.observations);
    put_u32(bytes, c.map_id);
  }
  write_file_atomically(path, bytes);
}

std::vector<CloudPoint> read_ply(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw DataError(path, "cannot open the map file");
  const std::size_t count = parse_header(header_lines(in, path), path);
  const std::string body((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // Division, not count * 24: a huge count in a corrupt header must not overflow.
  if (body.size() / kRecordBytes < count)
    throw DataError(path, "truncated: the header announces " + std::to_string(count) + " points, the file holds " +
                              std::to_string(body.size()) + " bytes of " + std::to_string(kRecordBytes) + " per point");
  if (body.size() != count * kRecordBytes)
    throw DataError(path, "trailing bytes after the " + std::to_string(count) + " points the header announces");
  std::vector<CloudPoint> points;
  points.reserve(count);
  const auto* p = reinterpret_cast<const unsigned char*>(body.data());
  for (std::size_t i = 0; i < count; ++i) points.push_back(decode(p + i * kRecordBytes));
  return points;
}

// ---- floor ---------------------------------------------------------------------

namespace {

// Thresholds of floor_from_trajectory()'s fallback (documented in the header).
constexpr double kMinCrossTrackSpreadM = 0.2;
constexpr double kMinCrossTrackRatio = 0.05;
constexpr double kMaxTiltFromUpDeg = 45.0;

Eigen::Vector3d cameras_up(const std::vector<Eigen::Matrix3d>& rotations) {
  Eigen::Vector3d down = Eigen::Vector3d::Zero();
  for (const Eigen::Matrix3d& r : rotations) down += r.col(1);
  down /= static_cast<double>(rotations.size());
  // Rotations have unit columns: a mean this short means they disagree wildly.
  if (!(down.norm() > 0.1)) throw ConfigError("floor from trajectory: the cameras' y axes do not agree on a down direction");
  return -down.normalized();
}

Eigen::Vector3d mean_of(const std::vector<Eigen::Vector3d>& points) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : points) sum += p;
  return sum / static_cast<double>(points.size());
}

// The normal of the least-squares plane through the positions, oriented along
// `up`; `up` itself when the fit is degenerate.
Eigen::Vector3d trajectory_normal(const std::vector<Eigen::Vector3d>& positions, const Eigen::Vector3d& centre,
                                  const Eigen::Vector3d& up) {
  const auto n = static_cast<Eigen::Index>(positions.size());
  if (n < 3) return up;
  Eigen::MatrixX3d centred(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) centred.row(i) = (positions[static_cast<std::size_t>(i)] - centre).transpose();
  const Eigen::JacobiSVD<Eigen::MatrixX3d> svd(centred, Eigen::ComputeFullV);
  const Eigen::Vector3d s = svd.singularValues();
  const double cross_track_rms = s[1] / std::sqrt(static_cast<double>(n));
  if (cross_track_rms < kMinCrossTrackSpreadM || s[1] < kMinCrossTrackRatio * s[0]) return up;
  Eigen::Vector3d normal = svd.matrixV().col(2);
  if (normal.dot(up) < 0) normal = -normal;
  if (normal.dot(up) < std::cos(kMaxTiltFromUpDeg * std::numbers::pi / 180.0)) return up;
  return normal;
}

}  // namespace

FloorPlane floor_from_trajectory(const std::vector<Eigen::Vector3d>& camera_positions,
                                 const std::vector<Eigen::Matrix3d>& camera_rotations, double camera_height_m) {
  if (camera_positions.empty()) throw ConfigError("floor from trajectory: no camera poses");
  if (camera_positions.size() != camera_rotations.size())
    throw ConfigError("floor from trajectory: " + std::to_string(camera_positions.size()) + " positions but " +
                      std::to_string(camera_rotations.size()) + " rotations");
  if (!std::isfinite(camera_height_m)) throw ConfigError("floor from trajectory: the camera height is not finite");
  const Eigen::Vector3d up = cameras_up(camera_rotations);
  const Eigen::Vector3d centre = mean_of(camera_positions);
  if (!centre.allFinite()) throw ConfigError("floor from trajectory: a camera position is not finite");
  FloorPlane floor;
  floor.normal = trajectory_normal(camera_positions, centre, up);
  floor.offset = floor.normal.dot(centre) - camera_height_m;
  return floor;
}

FloorPlane floor_at_height(const Eigen::Vector3d& normal, double height) {
  if (!normal.allFinite() || normal.norm() < 1e-12) throw ConfigError("floor: the normal must be a finite non-zero vector");
  if (!std::isfinite(height)) throw ConfigError("floor: the height must be finite");
  return FloorPlane{normal.normalized(), height};
}

// ---- map filter ------------------------------------------------------------------

namespace {

struct Cell {
  std::int64_t x, y, z;
  bool operator==(const Cell&) const = default;
};

struct CellHash {
  std::size_t operator()(const Cell& c) const {
    // Large odd multipliers spread neighbouring cells over the table.
    const auto h = static_cast<std::uint64_t>(c.x) * 0x9E3779B97F4A7C15ull ^
                   static_cast<std::uint64_t>(c.y) * 0xC2B2AE3D27D4EB4Full ^
                   static_cast<std::uint64_t>(c.z) * 0x165667B19E3779F9ull;
    return static_cast<std::size_t>(h ^ (h >> 29));
  }
};

// Clamping keeps the cast defined for absurd coordinates; it only merges far
// cells, and every candidate gets an exact distance test, so counts stay right.
std::int64_t cell_index(double coordinate, double cell_size) {
  constexpr double kLimit = 1e15;
  return static_cast<std::int64_t>(std::clamp(std::floor(coordinate / cell_size), -kLimit, kLimit));
}

Cell cell_of(const Eigen::Vector3d& p, double cell_size) {
  return {cell_index(p.x(), cell_size), cell_index(p.y(), cell_size), cell_index(p.z(), cell_size)};
}

// The 27 cells around a cell, its own first: dense points reach the cap there.
std::array<Cell, 27> neighbour_offsets() {
  std::array<Cell, 27> offsets{};
  std::size_t k = 1;
  for (std::int64_t dx = -1; dx <= 1; ++dx)
    for (std::int64_t dy = -1; dy <= 1; ++dy)
      for (std::int64_t dz = -1; dz <= 1; ++dz)
        if (dx != 0 || dy != 0 || dz != 0) offsets[k++] = {dx, dy, dz};
  return offsets;
}

// The points sorted by cell, each cell one contiguous range: one hash look-up
// per neighbouring cell, then a scan through adjacent memory.
class CellGrid {
 public:
  CellGrid(const std::vector<Eigen::Vector3d>& positions, const std::vector<bool>& valid, double cell_size)
      : cell_size_(cell_size) {
    std::vector<std::pair<Cell, std::uint32_t>> cells;
    cells.reserve(positions.size());
    for (std::size_t i = 0; i < positions.size(); ++i)
      if (valid[i]) cells.emplace_back(cell_of(positions[i], cell_size), static_cast<std::uint32_t>(i));
    std::sort(cells.begin(), cells.end(), [](const auto& a, const auto& b) {
      return std::tie(a.first.x, a.first.y, a.first.z, a.second) < std::tie(b.first.x, b.first.y, b.first.z, b.second);
    });
    sorted_.reserve(cells.size());
    index_.reserve(cells.size());
    for (const auto& [cell, i] : cells) {
      const auto k = static_cast<std::uint32_t>(index_.size());
      ranges_.try_emplace(cell, k, k).first->second.second = k + 1;
      sorted_.push_back(positions[i]);
      index_.push_back(i);
    }
  }

  // Other points within `radius` (<= the cell size) of point i at p, up to cap.
  int neighbours(std::uint32_t i, const Eigen::Vector3d& p, double radius, int cap) const {
    static const std::array<Cell, 27> offsets = neighbour_offsets();
    const double r2 = radius * radius;
    const Cell c = cell_of(p, cell_size_);
    int count = 0;
    for (const Cell& d : offsets) {
      const auto it = ranges_.find({c.x + d.x, c.y + d.y, c.z + d.z});
      if (it == ranges_.end()) continue;
      for (std::uint32_t k = it->second.first; k < it->second.second; ++k) {
        if (index_[k] == i || (sorted_[k] - p).squaredNorm() > r2) continue;
        if (++count == cap) return count;
      }
    }
    return count;
  }

 private:
  double cell_size_;
  std::vector<Eigen::Vector3d> sorted_;  // positions, cell by cell
  std::vector<std::uint32_t> index_;     // input index of sorted_[k]
  std::unordered_map<Cell, std::pair<std::uint32_t, std::uint32_t>, CellHash> ranges_;  // [begin, end) in sorted_
};

}  // namespace

std::vector<int> count_neighbours(const std::vector<CloudPoint>& points, double radius, int cap) {
  if (!(radius > 0.0) || !std::isfinite(radius))
    throw ConfigError("map filter: the neighbour radius must be a positive number of metres");
  // Double precision, so a distance of exactly the radius compares exactly.
  std::vector<Eigen::Vector3d> positions(points.size());
  std::vector<bool> valid(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    positions[i] = points[i].position.cast<double>();
    valid[i] = positions[i].allFinite();
  }
  const CellGrid grid(positions, valid, radius);
  std::vector<int> counts(points.size(), 0);
  for (std::size_t i = 0; i < points.size(); ++i)
    if (valid[i]) counts[i] = grid.neighbours(static_cast<std::uint32_t>(i), positions[i], radius, cap);
  return counts;
}

std::vector<CloudPoint> filter_map(const std::vector<CloudPoint>& points, const FloorPlane& floor,
                                   const MapFilterParams& params) {
  if (!(params.neighbour_radius_m > 0.0) || !std::isfinite(params.neighbour_radius_m))
    throw ConfigError("map filter: the neighbour radius must be a positive number of metres");
  if (params.min_neighbours < 0) throw ConfigError("map filter: min_neighbours must be >= 0");
  if (std::isnan(params.min_height_above_floor_m)) throw ConfigError("map filter: the minimum height is NaN");
  std::vector<CloudPoint> above;
  above.reserve(points.size());
  for (const CloudPoint& p : points) {
    const Eigen::Vector3d x = p.position.cast<double>();
    if (x.allFinite() && floor.height(x) >= params.min_height_above_floor_m) above.push_back(p);
  }
  if (params.min_neighbours == 0) return above;
  const std::vector<int> counts = count_neighbours(above, params.neighbour_radius_m, params.min_neighbours);
  std::vector<CloudPoint> kept;
  kept.reserve(above.size());
  for (std::size_t i = 0; i < above.size(); ++i)
    if (counts[i] >= params.min_neighbours) kept.push_back(above[i]);
  return kept;
}

}  // namespace firebot::slam
