#include <catch2/catch.hpp>

#include <Eigen/Geometry>
#include <algorithm>
#include <bit>
#include <cmath>
#include <fstream>
#include <limits>
#include <numbers>
#include <numeric>
#include <random>
#include <sstream>

#include "core/error.h"
#include "slam/point_cloud.h"
#include "tests/tests_support.h"

using namespace firebot;
using firebot::slam::CloudPoint;
using firebot::slam::FloorPlane;
using firebot::slam::MapFilterParams;

namespace {

std::string read_bytes(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

CloudPoint point(float x, float y, float z, float intensity = 0.f, std::uint32_t observations = 2,
                 std::uint32_t map_id = 0) {
  return CloudPoint{Eigen::Vector3f(x, y, z), intensity, observations, map_id};
}

std::vector<std::uint32_t> bits_of(const CloudPoint& p) {
  return {std::bit_cast<std::uint32_t>(p.position.x()), std::bit_cast<std::uint32_t>(p.position.y()),
          std::bit_cast<std::uint32_t>(p.position.z()), std::bit_cast<std::uint32_t>(p.intensity), p.observations,
          p.map_id};
}

std::vector<CloudPoint> awkward_points() {
  return {point(1.f, -2.5f, 3.25f, 255.f, 7, 0),
          point(-0.f, std::numeric_limits<float>::denorm_min(), std::numeric_limits<float>::max(), 0.f, 0, 1),
          point(1e-30f, -1e30f, 0.1f, 127.5f, 0xFFFFFFFFu, 0xFFFFFFFFu),
          point(std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(), 0.f, 3.f, 1, 2)};
}

// The header's lines, split at '\n', up to and including end_header.
std::vector<std::string> header_lines_of(const std::string& bytes) {
  const auto end = bytes.find("end_header\n");
  REQUIRE(end != std::string::npos);
  std::vector<std::string> lines;
  std::istringstream in(bytes.substr(0, end + 10));
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

bool same_positions(const std::vector<CloudPoint>& a, const std::vector<CloudPoint>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a[i].position != b[i].position) return false;
  return true;
}

FloorPlane flat_floor() { return slam::floor_at_height(Eigen::Vector3d::UnitZ(), 0.0); }

}  // namespace

TEST_CASE("map PLY: round trip is bit exact, little endian whatever the host") {
  testing::TempDir dir("firebot-ply");
  const auto file = dir.path() / "map.ply";
  const auto points = awkward_points();
  slam::write_ply(file, points);
  const auto back = slam::read_ply(file);
  REQUIRE(back.size() == points.size());
  for (std::size_t i = 0; i < points.size(); ++i) CHECK(bits_of(back[i]) == bits_of(points[i]));

  // The first record: 1.0f is 00 00 80 3f in little endian; observations 7 is 07 00 00 00.
  const std::string bytes = read_bytes(file);
  const std::string body = bytes.substr(slam::ply_header(points.size()).size());
  REQUIRE(body.size() == 24 * points.size());
  CHECK(body.substr(0, 4) == std::string("\x00\x00\x80\x3f", 4));
  CHECK(body.substr(16, 4) == std::string("\x07\x00\x00\x00", 4));

  // An empty map is a valid file too.
  slam::write_ply(file, {});
  CHECK(slam::read_ply(file).empty());
}

TEST_CASE("map PLY: the header is the standard one, with a comment on the fields") {
  testing::TempDir dir("firebot-ply");
  const auto file = dir.path() / "map.ply";
  slam::write_ply(file, awkward_points());
  const std::vector<std::string> lines = header_lines_of(read_bytes(file));
  REQUIRE(lines.size() == 11);
  CHECK(lines[0] == "ply");
  CHECK(lines[1] == "format binary_little_endian 1.0");
  CHECK(lines[2].rfind("comment ", 0) == 0);
  CHECK_THAT(lines[2], Catch::Contains("intensity: thermal grey value 0-255") &&
                           Catch::Contains("observations: number of keyframes") && Catch::Contains("map_id"));
  CHECK(lines[3] == "element vertex 4");
  CHECK(lines[4] == "property float x");
  CHECK(lines[5] == "property float y");
  CHECK(lines[6] == "property float z");
  CHECK(lines[7] == "property float intensity");
  CHECK(lines[8] == "property uint observations");
  CHECK(lines[9] == "property uint map_id");
  CHECK(lines[10] == "end_header");
  // Nothing but the map is left in the folder (the temporary was renamed).
  CHECK(std::distance(std::filesystem::directory_iterator(dir.path()), std::filesystem::directory_iterator()) == 1);
}

TEST_CASE("map PLY: truncated, padded or foreign files are DataErrors naming the file") {
  testing::TempDir dir("firebot-ply");
  const auto file = dir.path() / "map.ply";
  slam::write_ply(file, awkward_points());
  const std::string bytes = read_bytes(file);

  testing::write_text(file, bytes.substr(0, bytes.size() - 5));
  CHECK_THROWS_AS(slam::read_ply(file), DataError);
  CHECK_THROWS_WITH(slam::read_ply(file), Catch::Contains(file.string()) && Catch::Contains("truncated"));

  testing::write_text(file, bytes.substr(0, 40));  // cut inside the header
  CHECK_THROWS_WITH(slam::read_ply(file), Catch::Contains(file.string()) && Catch::Contains("end_header"));

  testing::write_text(file, bytes + "x");
  CHECK_THROWS_WITH(slam::read_ply(file), Catch::Contains(file.string()) && Catch::Contains("trailing"));

  std::string ascii = bytes;
  ascii.replace(ascii.find("binary_little_endian"), 20, "ascii");
  testing::write_text(file, ascii);
  CHECK_THROWS_WITH(slam::read_ply(file), Catch::Contains(file.string()) && Catch::Contains("format"));

  std::string renamed = bytes;
  renamed.replace(renamed.find("property uint map_id") + 14, 6, "map_ix");
  testing::write_text(file, renamed);
  CHECK_THROWS_WITH(slam::read_ply(file), Catch::Contains(file.string()) && Catch::Contains("map_ix"));

  CHECK_THROWS_WITH(slam::read_ply(dir.path() / "none.ply"), Catch::Contains("none.ply"));
}

TEST_CASE("map PLY: a write replaces the old file whole, and a failed write names the file") {
  testing::TempDir dir("firebot-ply");
  const auto file = dir.path() / "map.ply";
  slam::write_ply(file, awkward_points());
  slam::write_ply(file, {point(1, 2, 3)});
  REQUIRE(slam::read_ply(file).size() == 1);
  const auto missing = dir.path() / "no-such-folder" / "map.ply";
  CHECK_THROWS_AS(slam::write_ply(missing, {}), DataError);
  CHECK_THROWS_WITH(slam::write_ply(missing, {}), Catch::Contains(missing.string()));
}

TEST_CASE("map filter: floor points and isolated points go, dense clusters stay, in input order") {
  std::vector<CloudPoint> cloud;
  // 20 points within 10 cm of (1, 1, 1): 19 neighbours each.
  for (int i = 0; i < 20; ++i)
    cloud.push_back(point(1.f + 0.005f * static_cast<float>(i), 1.f - 0.004f * static_cast<float>(i % 5), 1.f, 0, 3, 0));
  cloud.push_back(point(5.f, 5.f, 1.f));  // isolated
  // A second cluster low over the floor, with a point 3 cm above the floor in it.
  for (int i = 0; i < 10; ++i) cloud.push_back(point(3.f + 0.01f * static_cast<float>(i), 3.f, 0.12f));
  const std::size_t at_3cm = cloud.size();
  cloud.push_back(point(3.05f, 3.f, 0.03f));
  cloud.push_back(point(-4.f, 0.f, 2.f));  // isolated

  const auto kept = slam::filter_map(cloud, flat_floor(), MapFilterParams{});
  std::vector<CloudPoint> expected(cloud.begin(), cloud.begin() + 20);
  expected.insert(expected.end(), cloud.begin() + 21, cloud.begin() + 31);
  CHECK(same_positions(kept, expected));
  // Without the height rule the 3 cm point is kept: the height removed it.
  MapFilterParams no_height;
  no_height.min_height_above_floor_m = -1.0;
  const auto kept_low = slam::filter_map(cloud, flat_floor(), no_height);
  CHECK(kept_low.size() == 31);
  CHECK(kept_low.back().position == cloud[at_3cm].position);
}

TEST_CASE("map filter boundaries: exactly at the height, exactly min_neighbours, exactly at the radius are kept") {
  MapFilterParams params;
  params.min_height_above_floor_m = 0.0625;  // exact in binary, so "exactly at" is exact
  params.min_neighbours = 0;
  const float below = std::nextafter(0.0625f, 0.f);
  const auto by_height = slam::filter_map({point(0, 0, 0.0625f), point(1, 0, below)}, flat_floor(), params);
  REQUIRE(by_height.size() == 1);
  CHECK(by_height[0].position.z() == 0.0625f);

  // A centre with 6 neighbours exactly 0.25 m away along the axes and 2 closer: 8.
  const float c = 2.f;
  std::vector<CloudPoint> star = {point(c, c, c),
                                  point(c + 0.25f, c, c), point(c - 0.25f, c, c),
                                  point(c, c + 0.25f, c), point(c, c - 0.25f, c),
                                  point(c, c, c + 0.25f), point(c, c, c - 0.25f),
                                  point(c + 0.125f, c, c), point(c, c + 0.125f, c)};
  CHECK(slam::count_neighbours(star, 0.25)[0] == 8);  // the centre does not count itself
  const auto kept = slam::filter_map(star, flat_floor(), MapFilterParams{});
  REQUIRE(kept.size() == 1);  // every other point has at most 3 neighbours
  CHECK(kept[0].position == star[0].position);
  // One neighbour just beyond the radius: 7, the centre goes.
  star[1].position.x() = std::nextafter(c + 0.25f, 10.f);
  CHECK(slam::count_neighbours(star, 0.25)[0] == 7);
  CHECK(slam::filter_map(star, flat_floor(), MapFilterParams{}).empty());
  // A duplicate of a point is a neighbour of it.
  CHECK(slam::count_neighbours({point(0, 0, 1), point(0, 0, 1)}, 0.25) == std::vector<int>{1, 1});
}

TEST_CASE("neighbour counts match brute force on a random cloud, cell borders and duplicates included") {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> coordinate(-1.f, 1.f);
  std::vector<CloudPoint> cloud;
  for (int i = 0; i < 1700; ++i) cloud.push_back(point(coordinate(rng), coordinate(rng), coordinate(rng)));
  // On the grid's cell borders (multiples of the radius) and at exactly the radius from each other.
  for (int i = 0; i < 250; ++i)
    cloud.push_back(point(0.125f * std::round(8 * coordinate(rng)), 0.25f * std::round(4 * coordinate(rng)),
                          0.125f * std::round(8 * coordinate(rng))));
  for (int i = 0; i < 50; ++i) cloud.push_back(cloud[static_cast<std::size_t>(i) * 7]);
  REQUIRE(cloud.size() == 2000);

  const double radius = 0.25;
  std::vector<int> brute(cloud.size(), 0);
  for (std::size_t i = 0; i < cloud.size(); ++i)
    for (std::size_t j = 0; j < cloud.size(); ++j)
      if (i != j && (cloud[i].position.cast<double>() - cloud[j].position.cast<double>()).norm() <= radius) ++brute[i];
  const auto counts = slam::count_neighbours(cloud, radius);
  CHECK(counts == brute);
  const auto mean = std::accumulate(brute.begin(), brute.end(), 0.0) / static_cast<double>(brute.size());
  CHECK(mean > 8.0);  // the threshold is inside the range the cloud covers: a real test of the filter

  const auto capped = slam::count_neighbours(cloud, radius, 8);
  for (std::size_t i = 0; i < cloud.size(); ++i) REQUIRE(capped[i] == std::min(brute[i], 8));

  MapFilterParams params;
  params.min_height_above_floor_m = -10.0;
  std::vector<CloudPoint> expected;
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (brute[i] >= params.min_neighbours) expected.push_back(cloud[i]);
  CHECK(same_positions(slam::filter_map(cloud, flat_floor(), params), expected));
}

TEST_CASE("map filter: bad parameters and non-finite points") {
  MapFilterParams params;
  params.neighbour_radius_m = 0.0;
  CHECK_THROWS_AS(slam::filter_map({}, flat_floor(), params), ConfigError);
  params = {};
  params.min_neighbours = -1;
  CHECK_THROWS_AS(slam::filter_map({}, flat_floor(), params), ConfigError);
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  const std::vector<CloudPoint> odd = {point(nan, 0, 1), point(0, 0, inf), point(0, 0, 1), point(0, 0, 1)};
  CHECK(slam::count_neighbours(odd, 0.25) == std::vector<int>{0, 0, 1, 1});
  params = {};
  params.min_neighbours = 1;
  CHECK(slam::filter_map(odd, flat_floor(), params).size() == 2);
}

namespace {

// A camera looking along `forward` with its image y axis along -up, pitched down by `pitch_deg`.
Eigen::Matrix3d camera_rotation(const Eigen::Vector3d& forward, const Eigen::Vector3d& up, double pitch_deg) {
  Eigen::Matrix3d r;
  r.col(2) = forward.normalized();
  r.col(1) = -up.normalized();
  r.col(0) = r.col(1).cross(r.col(2));
  return r * Eigen::AngleAxisd(-pitch_deg * std::numbers::pi / 180.0, Eigen::Vector3d::UnitX()).toRotationMatrix();
}

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180.0 / std::numbers::pi;
}

}  // namespace

TEST_CASE("floor from a circular drive at 0.5 m over a tilted floor: the plane within 1 mm and 0.1 degree") {
  const Eigen::Vector3d n = Eigen::AngleAxisd(0.2, Eigen::Vector3d(1, 2, 0).normalized()) * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d e1 = n.unitOrthogonal(), e2 = n.cross(e1);
  const Eigen::Vector3d on_floor(1.0, 2.0, -0.3);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> bump(-0.001, 0.001);  // 1 mm of uneven floor
  std::vector<Eigen::Vector3d> positions;
  std::vector<Eigen::Matrix3d> rotations;
  for (int i = 0; i < 120; ++i) {
    const double t = 2 * std::numbers::pi * i / 120;
    const Eigen::Vector3d radial = std::cos(t) * e1 + std::sin(t) * e2;
    positions.push_back(on_floor + (0.5 + bump(rng)) * n + 3.0 * radial);
    // Pitched down 15 degrees: the cameras' up is not the floor's normal, the fit must be.
    rotations.push_back(camera_rotation(-std::sin(t) * e1 + std::cos(t) * e2, n, 15.0));
  }
  const FloorPlane floor = slam::floor_from_trajectory(positions, rotations, 0.5);
  CHECK(angle_deg(floor.normal, n) < 0.1);
  CHECK(std::abs(floor.normal.norm() - 1.0) < 1e-12);
  CHECK(std::abs(floor.height(on_floor)) < 0.001);
  CHECK(std::abs(floor.height(on_floor + 4.0 * e1 - 2.0 * e2)) < 0.001);
  CHECK(std::abs(floor.height(on_floor + 0.5 * n) - 0.5) < 0.001);
}

TEST_CASE("floor from a straight or short drive falls back to the cameras' up") {
  const Eigen::Vector3d n = Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX()) * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d along = n.unitOrthogonal(), across = n.cross(along);
  std::vector<Eigen::Vector3d> positions;
  std::vector<Eigen::Matrix3d> rotations;
  for (int i = 0; i < 50; ++i) {
    // 5 m straight with a 1 cm sideways wobble and a 2 cm vertical one: a plane fit would roll freely.
    positions.push_back(0.1 * i * along + 0.01 * std::sin(i) * across + 0.02 * std::cos(1.3 * i) * n);
    rotations.push_back(camera_rotation(along, n, 0.0));
  }
  const FloorPlane straight = slam::floor_from_trajectory(positions, rotations, 0.4);
  CHECK(angle_deg(straight.normal, n) < 1e-9);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : positions) mean += p;
  mean /= 50.0;
  CHECK(std::abs(straight.height(mean) - 0.4) < 1e-9);

  // Two poses, pitched 20 degrees: up is the cameras' (pitched) up.
  const std::vector<Eigen::Matrix3d> pitched(2, camera_rotation(along, n, 20.0));
  const FloorPlane short_drive = slam::floor_from_trajectory({Eigen::Vector3d::Zero(), along}, pitched, 0.4);
  CHECK(angle_deg(short_drive.normal, -pitched[0].col(1)) < 1e-9);
  CHECK(angle_deg(short_drive.normal, n) == Approx(20.0).margin(1e-6));

  CHECK_THROWS_AS(slam::floor_from_trajectory({}, {}, 0.4), ConfigError);
  CHECK_THROWS_AS(slam::floor_from_trajectory({Eigen::Vector3d::Zero()}, {}, 0.4), ConfigError);
}

TEST_CASE("floor at a configured height") {
  const FloorPlane floor = slam::floor_at_height(Eigen::Vector3d(0, 0, 2), -0.5);
  CHECK(floor.normal == Eigen::Vector3d::UnitZ());
  CHECK(floor.height(Eigen::Vector3d(3, 4, 0)) == 0.5);
  CHECK(floor.height(Eigen::Vector3d(0, 0, -1)) == -0.5);
  CHECK_THROWS_AS(slam::floor_at_height(Eigen::Vector3d::Zero(), 0.0), ConfigError);
}
